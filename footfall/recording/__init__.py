"""Recordings of the bus: MCAP files holding the exact payload bytes (docs/recording.md).

``writer.BagWriter`` writes (crash-safe, a chunk flushed at least every second),
``reader.iter_messages`` / ``reader.BagScanner`` read (closed cleanly or not), ``info.read_info``
summarises.  The bus-facing parts are ``recorder`` (``footfall record``) and ``player``
(``footfall replay``).
"""

from footfall.recording.info import BagInfo, TopicStats, read_info
from footfall.recording.reader import BagChannel, BagMessage, BagScanner, iter_messages
from footfall.recording.schemas import TopicSchema, schema_for, schema_for_type
from footfall.recording.writer import BagWriter

__all__ = [
    "BagChannel", "BagInfo", "BagMessage", "BagScanner", "BagWriter", "TopicSchema",
    "TopicStats", "iter_messages", "read_info", "schema_for", "schema_for_type",
]
