"""Flight-log formats: one module per format, each reading a log into
:class:`~windval.io.logs.streams.UasStreams` (canonical streams on UTC) and nothing more.

Adding a format: write a module with a sniffer and ``<fmt>_streams(path, *, start_time=None,
**options) -> UasStreams`` and a ``READER = Reader(kind="log", ...)``, and list it in
:data:`LOG_READERS`. The UAS state dataset is built from the streams by
:func:`windval.state.build_state`, the same for every format.
"""

import dataclasses

from windval.io.logs import dataflash, rosbag, tabular, tlog, ulog
from windval.io.logs.streams import LOG_OPTIONS

__all__ = ["LOG_READERS", "LOG_OPTIONS"]

#: Every flight-log format windval reads (the one table).
LOG_READERS = tuple(
    dataclasses.replace(reader, options={**LOG_OPTIONS, **reader.options})
    for reader in (
        dataflash.READER,
        dataflash.TEXT_READER,
        tlog.READER,
        ulog.READER,
        tabular.READER,
        rosbag.READER,
    )
)
