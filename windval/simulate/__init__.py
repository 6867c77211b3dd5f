"""The digital twin: simulated flights (and, later, instruments) written as raw files."""

from windval.simulate.flight_log import KENTLAND, write_dataflash_log

__all__ = ["KENTLAND", "write_dataflash_log"]
