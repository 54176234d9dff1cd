"""Campaigns: many turbulent cases × estimator methods, on Dask."""

from towerwind.campaign.config import CampaignConfig, CaseSpec, load_campaign
from towerwind.campaign.runner import CampaignResult, case_key, run_campaign

__all__ = ["CampaignConfig", "CampaignResult", "CaseSpec", "case_key", "load_campaign",
           "run_campaign"]
