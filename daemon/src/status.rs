//! Status: the JSON form lives in the protocol module (babblectl prints it too).

pub use babble_protocol::status_json::to_json;
