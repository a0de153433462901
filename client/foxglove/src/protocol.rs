//! The Foxglove WebSocket protocol's messages that steady serves, as bytes: JSON for
//! control, little-endian binary for data (github.com/foxglove/ws-protocol, docs/spec.md).
//! `foxglove.sdk.v1` and its older name `foxglove.websocket.v1` are the same messages.

use base64::prelude::*;
use serde_json::{Value, json};

/// The subprotocols served, the one preferred first.
pub const SUBPROTOCOLS: [&str; 2] = ["foxglove.sdk.v1", "foxglove.websocket.v1"];

/// The served subprotocol a client offers (its `Sec-WebSocket-Protocol` values), if any.
pub fn choose_subprotocol<'a>(offered: impl IntoIterator<Item = &'a str>) -> Option<&'static str> {
    let offered: Vec<&str> = offered.into_iter().map(str::trim).collect();
    SUBPROTOCOLS
        .into_iter()
        .find(|served| offered.contains(served))
}

/// One channel as advertised: its id, topic, message encoding and schema.
#[derive(Debug, Clone)]
pub struct ChannelInfo {
    pub id: u32,
    pub topic: &'static str,
    pub encoding: String,
    pub schema_name: String,
    pub schema_encoding: String,
    pub schema: Vec<u8>,
}

/// One service as advertised, its request and response as JSON Schemas.
#[derive(Debug, Clone, Copy)]
pub struct ServiceInfo {
    pub id: u32,
    pub name: &'static str,
    pub request_schema: &'static str,
    pub response_schema: &'static str,
}

pub fn server_info(name: &str, capabilities: &[&str], encodings: &[&str], session: &str) -> String {
    json!({
        "op": "serverInfo",
        "name": name,
        "capabilities": capabilities,
        "supportedEncodings": encodings,
        "metadata": {},
        "sessionId": session,
    })
    .to_string()
}

pub fn advertise(channels: &[ChannelInfo]) -> String {
    let channels: Vec<Value> = channels
        .iter()
        .map(|c| {
            // Binary schemas (protobuf's descriptor sets) travel as base64, text ones as text.
            let schema = match c.schema_encoding.as_str() {
                "protobuf" | "flatbuffer" => BASE64_STANDARD.encode(&c.schema),
                _ => String::from_utf8_lossy(&c.schema).into_owned(),
            };
            json!({
                "id": c.id,
                "topic": c.topic,
                "encoding": c.encoding,
                "schemaName": c.schema_name,
                "schema": schema,
                "schemaEncoding": c.schema_encoding,
            })
        })
        .collect();
    json!({"op": "advertise", "channels": channels}).to_string()
}

pub fn advertise_services(services: &[ServiceInfo]) -> String {
    let services: Vec<Value> = services
        .iter()
        .map(|s| {
            let bare = s.name.trim_start_matches('/');
            let schema = |name: String, schema: &str| {
                json!({
                    "encoding": "json",
                    "schemaName": name,
                    "schemaEncoding": "jsonschema",
                    "schema": schema,
                })
            };
            json!({
                "id": s.id,
                "name": s.name,
                "type": bare,
                "request": schema(format!("steady{}", s.name), s.request_schema),
                "response": schema("steady.CommandAnswer".into(), s.response_schema),
            })
        })
        .collect();
    json!({"op": "advertiseServices", "services": services}).to_string()
}

/// `status`: 0 info, 1 warning, 2 error.
pub fn status(level: u8, message: &str) -> String {
    json!({"op": "status", "level": level, "message": message}).to_string()
}

pub fn service_call_failure(service_id: u32, call_id: u32, message: &str) -> String {
    json!({
        "op": "serviceCallFailure",
        "serviceId": service_id,
        "callId": call_id,
        "message": message,
    })
    .to_string()
}

/// Opcode 1: one message on a subscription, at its log time.
pub fn message_data(subscription_id: u32, log_time_ns: u64, payload: &[u8]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(13 + payload.len());
    bytes.push(1);
    bytes.extend(subscription_id.to_le_bytes());
    bytes.extend(log_time_ns.to_le_bytes());
    bytes.extend(payload);
    bytes
}

/// Opcode 3: a call's answer.
pub fn service_call_response(service_id: u32, call_id: u32, payload: &[u8]) -> Vec<u8> {
    let mut bytes = vec![3];
    bytes.extend(service_id.to_le_bytes());
    bytes.extend(call_id.to_le_bytes());
    bytes.extend(4u32.to_le_bytes());
    bytes.extend(b"json");
    bytes.extend(payload);
    bytes
}

/// Opcode 4: a fetched asset, or why not.
pub fn fetch_asset_response(request_id: u32, asset: Result<&[u8], &str>) -> Vec<u8> {
    let mut bytes = vec![4];
    bytes.extend(request_id.to_le_bytes());
    match asset {
        Ok(data) => {
            bytes.push(0);
            bytes.extend(0u32.to_le_bytes());
            bytes.extend(data);
        }
        Err(reason) => {
            bytes.push(1);
            bytes.extend((reason.len() as u32).to_le_bytes());
            bytes.extend(reason.as_bytes());
        }
    }
    bytes
}

/// What a client asks; anything else is refused with a sentence.
#[derive(Debug, Clone, PartialEq)]
pub enum ClientMessage {
    /// (subscription id, channel id) pairs.
    Subscribe(Vec<(u32, u32)>),
    Unsubscribe(Vec<u32>),
    FetchAsset {
        uri: String,
        request_id: u32,
    },
    ServiceCall {
        service_id: u32,
        call_id: u32,
        encoding: String,
        payload: Vec<u8>,
    },
}

/// Why a peer's message is not one this server reads; sent back to it as a status.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Malformed {
    #[error("not JSON: {0}")]
    NotJson(String),
    #[error("`{key}` must be a 32-bit unsigned number, got {got}")]
    NotU32 { key: String, got: String },
    #[error("`{0}` must be a list")]
    NotList(&'static str),
    #[error("`uri` must be a string")]
    UriNotText,
    #[error("op `{0}` is not served here")]
    Op(String),
    #[error("no `op`")]
    NoOp,
    #[error("binary message of {0} bytes is cut short")]
    CutShort(usize),
    #[error("encoding of {0} bytes runs past the message")]
    EncodingPastEnd(usize),
    #[error("binary opcode {0} is not served here")]
    BinaryOp(u8),
    #[error("empty binary message")]
    Empty,
}

fn u32_field(v: &Value, key: &str) -> Result<u32, Malformed> {
    u32_of(&v[key], key)
}

fn u32_of(v: &Value, key: &str) -> Result<u32, Malformed> {
    v.as_u64()
        .and_then(|n| u32::try_from(n).ok())
        .ok_or_else(|| Malformed::NotU32 {
            key: key.into(),
            got: v.to_string(),
        })
}

pub fn parse_text(text: &str) -> Result<ClientMessage, Malformed> {
    let v: Value = serde_json::from_str(text).map_err(|e| Malformed::NotJson(e.to_string()))?;
    let list = |key: &'static str| -> Result<Vec<Value>, Malformed> {
        v[key].as_array().cloned().ok_or(Malformed::NotList(key))
    };
    match v["op"].as_str() {
        Some("subscribe") => list("subscriptions")?
            .iter()
            .map(|s| Ok((u32_field(s, "id")?, u32_field(s, "channelId")?)))
            .collect::<Result<_, Malformed>>()
            .map(ClientMessage::Subscribe),
        Some("unsubscribe") => list("subscriptionIds")?
            .iter()
            .map(|id| u32_of(id, "subscriptionIds"))
            .collect::<Result<_, Malformed>>()
            .map(ClientMessage::Unsubscribe),
        Some("fetchAsset") => Ok(ClientMessage::FetchAsset {
            uri: v["uri"].as_str().ok_or(Malformed::UriNotText)?.to_string(),
            request_id: u32_field(&v, "requestId")?,
        }),
        Some(op) => Err(Malformed::Op(op.into())),
        None => Err(Malformed::NoOp),
    }
}

pub fn parse_binary(bytes: &[u8]) -> Result<ClientMessage, Malformed> {
    let word = |at: usize| -> Result<u32, Malformed> {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .ok_or(Malformed::CutShort(bytes.len()))
    };
    match bytes.first() {
        Some(2) => {
            let (service_id, call_id, len) = (word(1)?, word(5)?, word(9)? as usize);
            let encoding = bytes
                .get(13..13usize.saturating_add(len))
                .ok_or(Malformed::EncodingPastEnd(len))?;
            Ok(ClientMessage::ServiceCall {
                service_id,
                call_id,
                encoding: String::from_utf8_lossy(encoding).into_owned(),
                payload: bytes[13 + len..].to_vec(),
            })
        }
        Some(op) => Err(Malformed::BinaryOp(*op)),
        None => Err(Malformed::Empty),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_names_of_the_protocol_are_served_the_newer_preferred() {
        assert_eq!(
            choose_subprotocol(["foxglove.websocket.v1"]),
            Some("foxglove.websocket.v1")
        );
        assert_eq!(
            choose_subprotocol(["foxglove.websocket.v1", " foxglove.sdk.v1"]),
            Some("foxglove.sdk.v1")
        );
        assert_eq!(choose_subprotocol(["foxglove.sdk.v1.1"]), None);
        assert_eq!(choose_subprotocol([]), None);
    }

    #[test]
    fn client_messages_are_read_and_malformed_ones_refused_with_the_reason() {
        assert_eq!(
            parse_text(r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":3}]}"#),
            Ok(ClientMessage::Subscribe(vec![(1, 3)]))
        );
        assert_eq!(
            parse_text(r#"{"op":"unsubscribe","subscriptionIds":[1,2]}"#),
            Ok(ClientMessage::Unsubscribe(vec![1, 2]))
        );
        assert!(
            parse_text(r#"{"op":"subscribe","subscriptions":[{"id":-1,"channelId":3}]}"#)
                .unwrap_err()
                .to_string()
                .contains("`id` must be a 32-bit unsigned number")
        );
        assert!(
            parse_text(r#"{"op":"setParameters"}"#)
                .unwrap_err()
                .to_string()
                .contains("not served")
        );
        let mut call = vec![2];
        call.extend(7u32.to_le_bytes());
        call.extend(9u32.to_le_bytes());
        call.extend(4u32.to_le_bytes());
        call.extend(b"json{}");
        assert_eq!(
            parse_binary(&call),
            Ok(ClientMessage::ServiceCall {
                service_id: 7,
                call_id: 9,
                encoding: "json".into(),
                payload: b"{}".to_vec()
            })
        );
        // An encoding length past the end, a cut header, an unknown opcode.
        call[9..13].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(
            parse_binary(&call)
                .unwrap_err()
                .to_string()
                .contains("runs past")
        );
        assert!(
            parse_binary(&[2, 0, 0])
                .unwrap_err()
                .to_string()
                .contains("cut short")
        );
        assert!(
            parse_binary(&[1])
                .unwrap_err()
                .to_string()
                .contains("opcode 1")
        );
    }

    #[test]
    fn data_and_answers_are_laid_out_as_the_spec_says() {
        let data = message_data(5, 0x0102_0304_0506_0708, b"xy");
        assert_eq!(data[0], 1);
        assert_eq!(&data[1..5], &5u32.to_le_bytes());
        assert_eq!(&data[5..13], &0x0102_0304_0506_0708u64.to_le_bytes());
        assert_eq!(&data[13..], b"xy");
        let failed = fetch_asset_response(3, Err("no"));
        assert_eq!(&failed[5..10], &[1, 2, 0, 0, 0]);
        assert_eq!(&failed[10..], b"no");
        let answer = service_call_response(1, 2, b"{}");
        assert_eq!(&answer[9..17], b"\x04\x00\x00\x00json");
    }
}
