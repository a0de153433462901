//! `steadyctl foxglove` against a real daemon and plant, with a real WebSocket client
//! speaking the Foxglove WebSocket protocol v1 (`foxglove.sdk.v1`, the SDK's name for `foxglove.websocket.v1`, as the Foxglove app offers it): it lists the channels,
//! subscribes, decodes JSON and protobuf messages, fetches the URDF, and (with
//! `--allow-commands` only) calls services that the daemon validates.

use base64::prelude::*;
use foxglove::Decode;
use foxglove::messages::{FrameTransforms, PoseInFrame};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::net::TcpStream;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};
use steady_ipc::Mode;
use steady_tests::{Rig, command};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

pub(crate) type Socket = WebSocket<MaybeTlsStream<TcpStream>>;

pub(crate) struct Server(Child);
impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `steadyctl foxglove` on a free port, once it says it listens: (server, port).
fn start_server(prefix: &str, extra: &[&str]) -> (Server, u16) {
    let mut args = vec!["foxglove", "--prefix", prefix, "--port", "0"];
    args.extend_from_slice(extra);
    start_steadyctl(&args)
}

/// `steadyctl ARGS` serving Foxglove (its args say where from), once it says it listens:
/// (server, port).
pub(crate) fn start_steadyctl(args: &[&str]) -> (Server, u16) {
    let mut child = command("steadyctl")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let port = steady_tests::foxglove_port(child.stdout.take().unwrap());
    (Server(child), port)
}

pub(crate) fn connect(port: u16) -> Socket {
    let mut request = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut socket, response) = tungstenite::connect(request).unwrap();
    assert_eq!(
        response.headers()["Sec-WebSocket-Protocol"],
        "foxglove.sdk.v1"
    );
    if let MaybeTlsStream::Plain(stream) = socket.get_mut() {
        stream
            .set_read_timeout(Some(Duration::from_secs(10)))
            .unwrap();
    }
    socket
}

/// Text messages until `op` has been seen (serverInfo, advertise, ...), by op.
pub(crate) fn read_until(socket: &mut Socket, op: &str) -> BTreeMap<String, Value> {
    let mut seen = BTreeMap::new();
    let since = Instant::now();
    while !seen.contains_key(op) {
        assert!(
            since.elapsed() < Duration::from_secs(10),
            "no {op}: {seen:?}"
        );
        if let Message::Text(text) = socket.read().unwrap() {
            let v: Value = serde_json::from_str(&text).unwrap();
            seen.insert(v["op"].as_str().unwrap().to_string(), v);
        }
    }
    seen
}

/// One data message: (subscription, log time, payload).
pub(crate) fn data(bytes: &[u8]) -> Option<(u32, u64, Vec<u8>)> {
    (bytes.first() == Some(&1)).then(|| {
        (
            u32::from_le_bytes(bytes[1..5].try_into().unwrap()),
            u64::from_le_bytes(bytes[5..13].try_into().unwrap()),
            bytes[13..].to_vec(),
        )
    })
}

/// Topic -> (channel id, message encoding, schema name, schema bytes).
pub(crate) fn channel_ids(advertise: &Value) -> Channels {
    advertise["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["topic"].as_str().unwrap().to_string(),
                (
                    c["id"].as_u64().unwrap(),
                    c["encoding"].as_str().unwrap().to_string(),
                    c["schemaName"].as_str().unwrap().to_string(),
                    // Binary schemas (protobuf) are base64 in the advertisement; text ones
                    // (jsonschema) as they are.
                    match c["schemaEncoding"].as_str() {
                        Some("protobuf") => BASE64_STANDARD
                            .decode(c["schema"].as_str().unwrap())
                            .unwrap(),
                        _ => c["schema"].as_str().unwrap().as_bytes().to_vec(),
                    },
                ),
            )
        })
        .collect()
}

/// Channels, as `channel_ids` read them.
pub(crate) type Channels = BTreeMap<String, (u64, String, String, Vec<u8>)>;

/// Subscribes to each (subscription id, topic).
pub(crate) fn subscribe(socket: &mut Socket, channels: &Channels, subs: &[(u32, &str)]) {
    let subscriptions: Vec<Value> = subs
        .iter()
        .map(|(id, topic)| json!({"id": id, "channelId": channels[*topic].0}))
        .collect();
    socket
        .send(Message::text(
            json!({"op": "subscribe", "subscriptions": subscriptions}).to_string(),
        ))
        .unwrap();
}

/// Every topic a layout names: message paths ("/pose.pose.position.x"), topic paths and
/// the 3D panel's topic keys.
fn collect_topics(v: &Value, into: &mut Vec<String>) {
    match v {
        Value::String(s) if s.starts_with('/') => {
            let topic = s.split(['.', '[']).next().unwrap().to_string();
            into.push(topic);
        }
        Value::Array(items) => items.iter().for_each(|i| collect_topics(i, into)),
        Value::Object(map) => {
            for (key, value) in map {
                if key.starts_with('/') {
                    into.push(key.clone());
                }
                collect_topics(value, into);
            }
        }
        _ => {}
    }
}

/// The tool's position in the model's frame, composed from a `/tf` message.
fn tool_position(tf: &FrameTransforms) -> [f64; 3] {
    let by_child: BTreeMap<&str, Isometry3<f64>> = tf
        .transforms
        .iter()
        .map(|t| {
            let (v, q) = (t.translation.unwrap(), t.rotation.unwrap());
            (
                t.child_frame_id.as_str(),
                Isometry3::from_parts(
                    Translation3::new(v.x, v.y, v.z),
                    UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z)),
                ),
            )
        })
        .collect();
    let pose = ["yaw", "upper_arm", "forearm", "tool"]
        .iter()
        .fold(Isometry3::identity(), |pose, frame| pose * by_child[frame]);
    pose.translation.vector.into()
}

#[test]
fn a_foxglove_client_lists_subscribes_decodes_and_fetches_the_arm() {
    // Lockstep: what the bridge serves does not depend on the host keeping time.
    let rig = Rig::start(
        "foxglove",
        &["--clock", "lockstep"],
        &["--clock", "lockstep"],
    );
    rig.wait_until(Duration::from_secs(20), |s| s.mode == Mode::Holding as u32);
    let (_server, port) = start_server(&rig.names.prefix, &[]);
    let mut socket = connect(port);
    let seen = read_until(&mut socket, "advertise");
    let info = &seen["serverInfo"];
    assert!(info["name"].as_str().unwrap().contains(&rig.names.prefix));
    let capabilities = info["capabilities"].as_array().unwrap();
    assert!(
        !capabilities.iter().any(|c| c == "services"),
        "read-only by default: {capabilities:?}"
    );

    // The recording's channels, the 3D ones among them, with its schemas.
    let channels = channel_ids(&seen["advertise"]);
    assert_eq!(channels.len(), steady_record::channels::TOPICS.len());
    for (topic, schema) in steady_record::channels::TOPICS {
        let (_, encoding, schema_name, _) = &channels[topic];
        let want = match topic {
            "/robot_description" => "json",
            _ => "protobuf",
        };
        assert_eq!(
            (encoding.as_str(), schema_name.as_str()),
            (want, schema),
            "{topic}"
        );
    }
    assert_eq!(channels["/tf"].2, "foxglove.FrameTransforms");
    assert_eq!(channels["/scene"].2, "foxglove.SceneUpdate");
    // steady's own types decode with the schema the server advertised, as the app does.
    let learning_pool =
        prost_reflect::DescriptorPool::decode(&channels["/learning"].3[..]).unwrap();
    let learning_type = learning_pool
        .get_message_by_name("learning.Learning")
        .unwrap();
    // The layout in the repo names only topics the server has.
    let layout: Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../docs/foxglove/steady.json"
        ))
        .unwrap(),
    )
    .unwrap();
    let mut named = Vec::new();
    collect_topics(&layout, &mut named);
    assert!(named.len() >= 8, "{named:?}");
    for topic in &named {
        assert!(
            channels.contains_key(topic),
            "the layout names {topic}, not served"
        );
    }

    subscribe(
        &mut socket,
        &channels,
        &[
            (1, "/pose"),
            (2, "/tf"),
            (3, "/learning"),
            (4, "/robot_description"),
        ],
    );
    let (mut poses, mut frames) = (BTreeMap::new(), BTreeMap::new());
    let mut learning = 0;
    let mut description = None;
    let since = Instant::now();
    while poses.len() < 50 || frames.len() < 50 || learning < 50 || description.is_none() {
        assert!(
            since.elapsed() < Duration::from_secs(20),
            "too few messages"
        );
        if let Message::Binary(bytes) = socket.read().unwrap()
            && let Some((sub, log_time, payload)) = data(&bytes)
        {
            match sub {
                1 => {
                    let pose = PoseInFrame::decode(payload.as_slice()).unwrap();
                    assert_eq!(pose.frame_id, "phantom_base");
                    let p = pose.pose.unwrap().position.unwrap();
                    poses.insert(log_time, [p.x, p.y, p.z]);
                }
                2 => {
                    frames.insert(
                        log_time,
                        FrameTransforms::decode(payload.as_slice()).unwrap(),
                    );
                }
                3 => {
                    let message = prost_reflect::DynamicMessage::decode(
                        learning_type.clone(),
                        payload.as_slice(),
                    )
                    .unwrap();
                    let payload_kg = message
                        .get_field_by_name("payload_estimate_kg")
                        .unwrap()
                        .as_f64()
                        .unwrap();
                    let forces = message.get_field_by_name("learned_force_n").unwrap();
                    assert_eq!(forces.as_list().unwrap().len(), 3);
                    // Within what the daemon accepts as a payload (2 kg): a decoded double,
                    // not misread bytes.
                    assert!(
                        payload_kg.is_finite() && payload_kg.abs() <= 2.0,
                        "{payload_kg} kg"
                    );
                    learning += 1;
                }
                // The URDF on its topic, as the 3D panel reads it live and on replay.
                4 => {
                    let v: Value = serde_json::from_slice(&payload).unwrap();
                    description = Some(v["data"].as_str().unwrap().to_string());
                }
                other => panic!("subscription {other}"),
            }
        }
    }
    // The arm's frames put the tool where the pose channel says, cycle for cycle.
    let mut matched = 0;
    for (log_time, tf) in &frames {
        if let Some(pose) = poses.get(log_time) {
            let tool = tool_position(tf);
            for i in 0..3 {
                assert!(
                    (tool[i] - pose[i]).abs() < 1e-9,
                    "{tool:?} against {pose:?}"
                );
            }
            matched += 1;
        }
    }
    assert!(matched >= 40, "{matched} cycles on both channels");
    // And where the daemon holds it.
    let status = rig.status();
    let last = poses.values().next_back().unwrap();
    for (held, served) in status.x_m.iter().zip(last) {
        assert!(
            (served - held).abs() < 0.002,
            "{last:?} against {:?}",
            status.x_m
        );
    }

    // The URDF, as the app's 3D panel fetches it.
    socket
        .send(Message::text(
            json!({"op": "fetchAsset", "uri": "package://steady/phantom.urdf", "requestId": 7})
                .to_string(),
        ))
        .unwrap();
    let urdf = loop {
        if let Message::Binary(bytes) = socket.read().unwrap()
            && bytes[0] == 4
        {
            assert_eq!(u32::from_le_bytes(bytes[1..5].try_into().unwrap()), 7);
            assert_eq!(bytes[5], 0, "fetch failed");
            let error_len = u32::from_le_bytes(bytes[6..10].try_into().unwrap()) as usize;
            break String::from_utf8(bytes[10 + error_len..].to_vec()).unwrap();
        }
    };
    assert!(
        urdf.contains("<robot name=\"phantom_premium_1_5a\">"),
        "{urdf}"
    );
    assert!(urdf.contains("length=\"0.215\""));
    assert_eq!(description.as_deref(), Some(urdf.as_str()));
    assert_eq!(channels["/robot_description"].2, "std_msgs/String");
}

/// Sends a service call; the daemon's answer, or the failure's message.
fn call(
    socket: &mut Socket,
    service_id: u32,
    call_id: u32,
    payload: &Value,
) -> Result<Value, String> {
    let mut bytes = vec![2u8];
    bytes.extend(service_id.to_le_bytes());
    bytes.extend(call_id.to_le_bytes());
    bytes.extend(4u32.to_le_bytes());
    bytes.extend(b"json");
    bytes.extend(payload.to_string().as_bytes());
    socket.send(Message::binary(bytes)).unwrap();
    let since = Instant::now();
    loop {
        assert!(
            since.elapsed() < Duration::from_secs(10),
            "no answer to call {call_id}"
        );
        match socket.read().unwrap() {
            Message::Binary(b) if b[0] == 3 => {
                assert_eq!(u32::from_le_bytes(b[5..9].try_into().unwrap()), call_id);
                let len = u32::from_le_bytes(b[9..13].try_into().unwrap()) as usize;
                return Ok(serde_json::from_slice(&b[13 + len..]).unwrap());
            }
            Message::Text(t) => {
                let v: Value = serde_json::from_str(&t).unwrap();
                if v["op"] == "serviceCallFailure" && v["callId"] == call_id {
                    return Err(v["message"].as_str().unwrap().to_string());
                }
            }
            _ => {}
        }
    }
}

#[test]
fn with_allow_commands_services_go_through_the_daemons_validation() {
    let rig = Rig::start(
        "foxglove-cmd",
        &["--clock", "lockstep"],
        &["--clock", "lockstep"],
    );
    rig.wait_until(Duration::from_secs(20), |s| s.mode == Mode::Holding as u32);
    let (_server, port) = start_server(&rig.names.prefix, &["--allow-commands"]);
    let mut socket = connect(port);
    let seen = read_until(&mut socket, "advertiseServices");
    let services: BTreeMap<String, u32> = seen["advertiseServices"]["services"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            (
                s["name"].as_str().unwrap().to_string(),
                s["id"].as_u64().unwrap() as u32,
            )
        })
        .collect();
    assert_eq!(
        services.keys().collect::<Vec<_>>(),
        ["/gains", "/hold", "/phri", "/set_point"]
    );
    // Refused by the daemon, with its code and sentence; nothing changed.
    let before = rig.status();
    let refused = call(
        &mut socket,
        services["/gains"],
        1,
        &json!({"stiffness_n_per_m": 900}),
    )
    .unwrap_err();
    assert!(
        refused.contains("refused (result 20)") && refused.contains("max_stiffness_n_per_m = 500"),
        "{refused}"
    );
    assert_eq!(rig.status().stiffness_n_per_m, before.stiffness_n_per_m);
    // Refused before sending: not a field of the service.
    let unknown = call(&mut socket, services["/gains"], 2, &json!({"km": 300})).unwrap_err();
    assert!(unknown.contains("unknown field `km`"), "{unknown}");
    // Applied: the answer is the state the command left, and status agrees.
    let applied = call(
        &mut socket,
        services["/gains"],
        3,
        &json!({"damping_n_s_per_m": 13.0}),
    )
    .unwrap();
    assert_eq!(applied["damping_n_s_per_m"], 13.0);
    assert_eq!(rig.status().damping_n_s_per_m, 13.0);
    let held = call(&mut socket, services["/hold"], 4, &json!({})).unwrap();
    assert_eq!(held["mode"], "holding");
}

/// `--allow-commands` on an address other than loopback
/// handed the arm to the network (docs/foxglove.md's second example did it). Refused in
/// one line before anything is opened; no daemon is needed to see it.
#[test]
fn commands_beyond_loopback_are_refused_in_one_line() {
    let out = command("steadyctl")
        .args(["foxglove", "--prefix", "nobody-here", "--port", "0"])
        .args(["--bind", "0.0.0.0", "--allow-commands"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains(
            "--allow-commands with --bind 0.0.0.0 would hand the arm to anyone who reaches the port"
        ),
        "{err}"
    );
}

/// Deliverable 1: clients that offer only the protocol's older name (the official client
/// library @foxglove/ws-protocol 0.8, and the tools built on it) are served the same
/// messages; the SDK's server answered them HTTP 400. A client offering no name of the
/// protocol is told which to offer.
#[test]
fn clients_offering_only_the_older_name_foxglove_websocket_v1_are_served() {
    let rig = Rig::start(
        "foxglove-v1",
        &["--clock", "lockstep"],
        &["--clock", "lockstep"],
    );
    rig.wait_until(Duration::from_secs(20), |s| s.mode == Mode::Holding as u32);
    let (_server, port) = start_server(&rig.names.prefix, &[]);
    let offer = |protocols: Option<&str>| {
        let mut request = format!("ws://127.0.0.1:{port}")
            .into_client_request()
            .unwrap();
        if let Some(p) = protocols {
            request
                .headers_mut()
                .insert("Sec-WebSocket-Protocol", p.parse().unwrap());
        }
        tungstenite::connect(request)
    };
    let (mut socket, response) = offer(Some("foxglove.websocket.v1")).unwrap();
    assert_eq!(
        response.headers()["Sec-WebSocket-Protocol"],
        "foxglove.websocket.v1"
    );
    if let MaybeTlsStream::Plain(stream) = socket.get_mut() {
        stream
            .set_read_timeout(Some(Duration::from_secs(10)))
            .unwrap();
    }
    let seen = read_until(&mut socket, "advertise");
    assert!(seen.contains_key("serverInfo"), "{seen:?}");
    assert_eq!(
        channel_ids(&seen["advertise"]).len(),
        steady_record::channels::TOPICS.len()
    );
    match offer(None) {
        Err(tungstenite::Error::Http(response)) => {
            assert_eq!(response.status(), 400);
            let body = String::from_utf8_lossy(response.body().as_deref().unwrap_or_default())
                .into_owned();
            assert!(
                body.contains("foxglove.sdk.v1, foxglove.websocket.v1"),
                "{body}"
            );
        }
        other => panic!("a client offering no subprotocol: {other:?}"),
    }
}
