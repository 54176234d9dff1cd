"""Judge estimates against truth: metrics, field maps, spectra, figures and reports.

* :mod:`~towerwind.evaluate.metrics`: thrust error (thesis Table 5.2), RMSE, bias,
  correlation (eq. 5.1), lag, band coherence, error by frequency band, H1 frequency
  response, Table 5.3 means, and the metric dictionaries ``wind_metrics`` /
  ``thrust_metrics``.
* :mod:`~towerwind.evaluate.maps`: mean-wind and correlation maps over the wind field
  (Figs 5.2, 5.3, 5.6), with the field/record time alignment.
* :mod:`~towerwind.evaluate.spectra`: Welch PSDs and the turbine frequencies (Figs 5.7-5.8).
* :mod:`~towerwind.evaluate.plots`: the figures; :mod:`~towerwind.evaluate.report`: the
  self-contained HTML/JSON report; :func:`evaluate_record`: all of it for one record.
"""

from __future__ import annotations

from towerwind.evaluate.evaluation import (
    EstimatePair,
    estimate_pairs,
    evaluate_record,
    read_estimates,
)
from towerwind.evaluate.maps import (
    as_wind_field,
    correlation_map,
    correlation_map_summary,
    field_simulation_time,
    mean_wind_map,
    rotor_disk_mask,
    rotor_disk_mean_wind,
)
from towerwind.evaluate.metrics import (
    COHERENCE_BANDS_HZ,
    ERROR_BANDS_HZ,
    band_coherence,
    band_error_rms,
    bias,
    coherence_spectrum,
    correlation,
    lag_seconds,
    mean_comparison,
    rmse,
    thrust_mean_abs_error_percent,
    thrust_metrics,
    transfer_function_estimate,
    wind_metrics,
)
from towerwind.evaluate.plots import (
    plot_band_errors,
    plot_correlation_map,
    plot_mean_wind_map,
    plot_spectra,
    plot_time_series,
    plot_transfer_function,
    release_figure,
    save_figure,
)
from towerwind.evaluate.report import Report, Section, software_versions
from towerwind.evaluate.spectra import (
    power_spectral_density,
    signal_spectra,
    turbine_frequencies,
)

__all__ = [
    "COHERENCE_BANDS_HZ",
    "ERROR_BANDS_HZ",
    "EstimatePair",
    "Report",
    "Section",
    "as_wind_field",
    "band_coherence",
    "band_error_rms",
    "bias",
    "coherence_spectrum",
    "correlation",
    "correlation_map",
    "correlation_map_summary",
    "estimate_pairs",
    "evaluate_record",
    "field_simulation_time",
    "lag_seconds",
    "mean_comparison",
    "mean_wind_map",
    "plot_band_errors",
    "plot_correlation_map",
    "plot_mean_wind_map",
    "plot_spectra",
    "plot_time_series",
    "plot_transfer_function",
    "power_spectral_density",
    "read_estimates",
    "release_figure",
    "rmse",
    "rotor_disk_mask",
    "rotor_disk_mean_wind",
    "save_figure",
    "signal_spectra",
    "software_versions",
    "thrust_mean_abs_error_percent",
    "thrust_metrics",
    "transfer_function_estimate",
    "turbine_frequencies",
    "wind_metrics",
]
