//! The Foxglove live view: a foxglove WebSocket client written in Python
//! (tests/python/foxglove_client.py, `websockets` and `protobuf`) against a real ckcmd
//! (`protocol`), and the shipped layout checked against Foxglove's layout structure,
//! the topics, and the fields of `ckcm.v1.Sample` (`layout`).

mod layout;
mod protocol;
