"""Reading and writing time-series records (OpenFAST ``.outb``/``.out``, netCDF, Parquet, CSV).

Records are ``xarray.Dataset`` objects with a uniform ``time`` coordinate (s) and data
variables named by OpenFAST channel, ``attrs["units"]`` as OpenFAST writes them.
"""

from __future__ import annotations

from towerwind.io.channels import CHANNELS, SI_CONVERSIONS, ChannelInfo, channel_info, si_conversion
from towerwind.io.records import (
    RecordWarning,
    channel_si,
    check_record,
    read_record,
    record_from_arrays,
    require_channels,
    time_slice,
    write_record,
)

__all__ = [
    "CHANNELS",
    "SI_CONVERSIONS",
    "ChannelInfo",
    "RecordWarning",
    "channel_info",
    "channel_si",
    "check_record",
    "read_record",
    "record_from_arrays",
    "require_channels",
    "si_conversion",
    "time_slice",
    "write_record",
]
