"""Bags: rosbag2-compatible MCAP writing, reading, repair, info and climb analysis (no rclpy).

Modules: msgdefs (schemas, type hashes), qos (offered QoS profiles), metadata
(metadata.yaml), writer (BagWriter), reader (BagReader, Decoder), repair, info,
selection (topic filters), cdr (fast decoders), analysis (climb metrics), plots.
"""

from .reader import BagReader, Decoder, RawMessage
from .writer import BagWriter, TopicSpec

__all__ = ["BagReader", "BagWriter", "Decoder", "RawMessage", "TopicSpec"]
