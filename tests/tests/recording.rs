//! `steadyctl record`, `export` and `plot` against a real lockstep daemon and plant: the
//! file is read back with the mcap crate, its protobuf decoded with the schemas it carries
//! (prost-reflect) and Foxglove's channels also with the SDK's own message types, and
//! compared, cycle by cycle, with the telemetry this test received from the daemon itself.

use foxglove::messages::JointStates;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::process::Stdio;
use std::time::{Duration, Instant};
use steady_ipc::*;
use steady_tests::{Proc, command, unique_prefix};

const CYCLE_TOPICS: [&str; 8] = [
    "/joint_states",
    "/pose",
    "/set_point",
    "/torque",
    "/learning",
    "/timing",
    "/tf",
    "/scene",
];

fn steadyctl(args: &[&str]) -> std::process::Output {
    command("steadyctl")
        .args(args)
        .env_remove("CARGO")
        .output()
        .unwrap()
}

/// A protobuf message as JSON, with the message type the channel's schema names.
fn decode(channel: &mcap::Channel, data: &[u8]) -> Value {
    if channel.message_encoding == "json" {
        return serde_json::from_slice(data).unwrap();
    }
    let schema = channel.schema.as_ref().unwrap();
    let pool = prost_reflect::DescriptorPool::decode(schema.data.as_ref()).unwrap();
    let descriptor = pool.get_message_by_name(&schema.name).unwrap();
    let message = prost_reflect::DynamicMessage::decode(descriptor, data).unwrap();
    let options = prost_reflect::SerializeOptions::new()
        .use_proto_field_name(true)
        .stringify_64_bit_integers(false)
        .skip_default_fields(false);
    message
        .serialize_with_options(serde_json::value::Serializer, &options)
        .unwrap()
}

fn number(v: &Value, path: &str) -> f64 {
    let mut v = v;
    for part in path.split('.') {
        v = match part.parse::<usize>() {
            Ok(i) => &v[i],
            Err(_) => &v[part],
        };
    }
    v.as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number in {v}"))
}

#[test]
fn a_recorded_lockstep_run_reads_back_cycle_for_cycle() {
    let prefix = unique_prefix("record");
    let names = ServiceNames::new(&prefix).unwrap();
    let dir = std::env::temp_dir().join(format!("steady-record-{prefix}"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("run.mcap");

    // What the daemon sends, as this test sees it, by cycle, from the first: the test makes
    // the service first, as the daemon's user and with its settings (a client only opens).
    steady_ipc::access::declare_serving();
    let node = services::node("test-recording").unwrap();
    let cycles = services::subscriber(
        &services::cycles(&node, &names).unwrap(),
        services::CYCLES_BUFFER,
    )
    .unwrap();
    let mut plant = Proc::spawn(
        "steady-plant",
        "steady-plant",
        &["sim", "--prefix", &prefix, "--payload", "0.125"],
    );
    let recorder = command("steadyctl")
        .args(["record", "--json", "--wait", "60", "--prefix", &prefix])
        .arg(&file)
        .env_remove("CARGO")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The recorder subscribes before the daemon publishes its first cycle.
    std::thread::sleep(Duration::from_millis(500));
    let blackbox = dir.join("blackbox").to_string_lossy().into_owned();
    let daemon = Proc::spawn(
        "steadyd",
        "steadyd",
        &[
            "--prefix",
            &prefix,
            "--clock",
            "lockstep",
            "--blackbox-dir",
            &blackbox,
        ],
    );

    let mut sent: BTreeMap<u64, Telemetry> = BTreeMap::new();
    let receive = |sent: &mut BTreeMap<u64, Telemetry>| {
        while let Some(t) = cycles.receive().unwrap() {
            sent.insert(t.payload().cycle, *t.payload());
        }
    };
    let since = Instant::now();
    // 2 s of control, then the plant dies: a stale-samples fault, which the recording
    // must carry with the daemon's reason.
    while sent.values().filter(|t| t.control_step > 0).count() < 2000 {
        assert!(
            since.elapsed() < Duration::from_secs(60),
            "the daemon did not run"
        );
        receive(&mut sent);
        std::thread::sleep(Duration::from_millis(1));
    }
    plant.signal(libc::SIGKILL);
    let _ = plant.child.wait();
    while !sent.values().any(|t| t.fault_bits != 0) {
        assert!(
            since.elapsed() < Duration::from_secs(60),
            "no fault after the plant died"
        );
        receive(&mut sent);
        std::thread::sleep(Duration::from_millis(1));
    }
    std::thread::sleep(Duration::from_millis(300));
    daemon.signal(libc::SIGTERM);
    let (code, err) = daemon.wait(Duration::from_secs(20));
    assert_eq!(code, Some(0), "steadyd: {err}");
    receive(&mut sent);
    let out = recorder.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "steadyctl record: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["ended"], "daemon_shut_down", "{summary}");

    // Every cycle the daemon ran, from its first, reached this test and the recorder.
    let first = *sent.keys().next().unwrap();
    let last = *sent.keys().next_back().unwrap();
    assert_eq!(first, 1);
    assert_eq!(sent.len() as u64, last, "this test missed cycles");
    assert_eq!(number(&summary, "recording.cycles"), last as f64);
    assert_eq!(number(&summary, "recording.dropped_cycles"), 0.0);

    let bytes = std::fs::read(&file).unwrap();
    let summary_section = mcap::read::Summary::read(&bytes).unwrap().unwrap();
    let channels: BTreeMap<String, (String, String, String)> = summary_section
        .channels
        .values()
        .map(|c| {
            let schema = c.schema.as_ref().expect("every channel has a schema");
            (
                c.topic.clone(),
                (
                    schema.name.clone(),
                    schema.encoding.clone(),
                    c.message_encoding.clone(),
                ),
            )
        })
        .collect();
    let expected: BTreeMap<&str, &str> = [
        ("/joint_states", "foxglove.JointStates"),
        ("/pose", "foxglove.PoseInFrame"),
        ("/set_point", "foxglove.PoseInFrame"),
        ("/torque", "torque.Torque"),
        ("/learning", "learning.Learning"),
        ("/timing", "timing.Timing"),
        ("/mode", "mode.Mode"),
        ("/fault", "fault.Fault"),
        ("/tf", "foxglove.FrameTransforms"),
        ("/scene", "foxglove.SceneUpdate"),
        ("/robot_description", "std_msgs/String"),
    ]
    .into();
    assert_eq!(
        channels.keys().map(String::as_str).collect::<BTreeSet<_>>(),
        expected.keys().copied().collect::<BTreeSet<_>>()
    );
    for (topic, (schema, schema_encoding, encoding)) in &channels {
        assert_eq!(schema, expected[topic.as_str()], "{topic}");
        // The URDF is JSON: Foxglove's 3D panel takes it from a std_msgs/String, a schema
        // name protobuf cannot have.
        let want = match topic.as_str() {
            "/robot_description" => ("jsonschema", "json"),
            _ => ("protobuf", "protobuf"),
        };
        assert_eq!(
            (schema_encoding.as_str(), encoding.as_str()),
            want,
            "{topic}"
        );
    }

    let mut by_topic: BTreeMap<String, Vec<Value>> = BTreeMap::new();
    let mut joint_states = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let v = decode(&m.channel, &m.data);
        if m.channel.topic == "/joint_states" {
            joint_states.push(<JointStates as prost::Message>::decode(&m.data[..]).unwrap());
        }
        by_topic.entry(m.channel.topic.clone()).or_default().push(v);
    }
    for topic in CYCLE_TOPICS {
        assert_eq!(by_topic[topic].len() as u64, last, "{topic} message count");
    }
    // The arm's URDF with the first cycle and each thousandth, so that a replay shows the
    // links wherever it starts.
    let descriptions = &by_topic["/robot_description"];
    assert_eq!(descriptions.len() as u64, last / 1000 + 1, "URDFs");
    for d in descriptions {
        let urdf = d["data"].as_str().unwrap();
        assert!(
            urdf.contains("<robot name=\"phantom_premium_1_5a\">"),
            "{urdf}"
        );
        assert_eq!(urdf.matches("<link ").count(), 5, "{urdf}");
    }
    // The values are the telemetry sent, bit for bit (protobuf's doubles are the f64s).
    let bits = |v: &Value, path: &str| number(v, path).to_bits();
    for (k, t) in sent.values().enumerate() {
        let torque = &by_topic["/torque"][k];
        assert_eq!(number(torque, "cycle") as u64, t.cycle);
        for j in 0..3 {
            assert_eq!(bits(torque, &format!("tau_nm.{j}")), t.tau_nm[j].to_bits());
            let joint = &by_topic["/joint_states"][k]["joints"][j];
            assert_eq!(bits(joint, "position"), t.q_rad[j].to_bits());
            // Foxglove's own type reads the same.
            let sdk = &joint_states[k].joints[j];
            assert_eq!(sdk.position.map(f64::to_bits), Some(t.q_rad[j].to_bits()));
            assert_eq!(sdk.effort.map(f64::to_bits), Some(t.tau_nm[j].to_bits()));
            assert_eq!(bits(joint, "effort"), t.tau_nm[j].to_bits());
            let learning = &by_topic["/learning"][k];
            assert_eq!(
                bits(learning, &format!("learned_force_n.{j}")),
                t.learned_force_n[j].to_bits()
            );
        }
        for (j, axis) in ["x", "y", "z"].iter().enumerate() {
            let at = format!("pose.position.{axis}");
            assert_eq!(bits(&by_topic["/pose"][k], &at), t.x_m[j].to_bits());
            assert_eq!(bits(&by_topic["/set_point"][k], &at), t.x_d_m[j].to_bits());
        }
        let timing = &by_topic["/timing"][k];
        assert_eq!(number(timing, "control_step") as u64, t.control_step);
        assert_eq!(
            timing["stale"].as_bool().unwrap(),
            t.flags & status_flags::STALE_CYCLE != 0
        );
        assert_eq!(number(timing, "compute_ns") as i64, t.compute_ns);
    }
    // Mode changes only, from start-up to the shutdown; one fault, with its reason.
    let modes: Vec<&str> = by_topic["/mode"]
        .iter()
        .map(|m| m["mode"].as_str().unwrap())
        .collect();
    // (Cycles before the first sample, if any, are Waiting.)
    let first_active = modes.iter().find(|m| **m != "Waiting");
    assert_eq!(first_active, Some(&"Starting"), "{modes:?}");
    assert!(modes.contains(&"Holding"), "{modes:?}");
    assert!(modes.contains(&"Fault"), "{modes:?}");
    assert_eq!(modes.last(), Some(&"ShuttingDown"), "{modes:?}");
    assert!(modes.len() < 10, "{modes:?}");
    // The plant's own bits reach the recording: a simulated plant says so once it runs.
    let holding = by_topic["/mode"]
        .iter()
        .find(|m| m["mode"] == "Holding")
        .unwrap();
    assert_eq!(holding["plant_simulated"], true, "{holding}");
    assert_eq!(holding["plant_watchdog_tripped"], false, "{holding}");
    let faults = &by_topic["/fault"];
    assert_eq!(faults.len(), 1, "{faults:?}");
    assert_eq!(
        number(&faults[0], "fault_bits") as u32,
        fault_bits::STALE_SAMPLES
    );
    assert!(
        faults[0]["reason"]
            .as_str()
            .unwrap()
            .contains("no encoder sample for"),
        "{}",
        faults[0]
    );

    // CSV: a row per message, the values as recorded.
    let csv_dir = dir.join("csv");
    steady_tests::run_ok(
        command("steadyctl")
            .args([
                "export",
                file.to_str().unwrap(),
                "--csv",
                csv_dir.to_str().unwrap(),
            ])
            .env_remove("CARGO"),
    );
    let torque = steady_tests::Csv::read(&csv_dir.join("torque.csv"));
    assert_eq!(
        torque.header,
        [
            "log_time_ns",
            "timestamp",
            "cycle",
            "tau_nm[0]",
            "tau_nm[1]",
            "tau_nm[2]",
            "winding_heat[0]",
            "winding_heat[1]",
            "winding_heat[2]"
        ]
    );
    let cycles: Vec<u64> = torque.column("cycle");
    assert_eq!(cycles.len() as u64, last);
    let t = sent.values().nth(1234).unwrap();
    assert_eq!(cycles[1234], t.cycle);
    assert_eq!(
        torque.column::<f64>("tau_nm[1]")[1234].to_bits(),
        t.tau_nm[1].to_bits()
    );
    assert_eq!(
        torque.column::<f64>("winding_heat[1]")[1234].to_bits(),
        t.winding_heat[1].to_bits()
    );
    for topic in [
        "joint_states",
        "pose",
        "set_point",
        "learning",
        "timing",
        "mode",
        "fault",
        "tf",
        "scene",
    ] {
        assert!(csv_dir.join(format!("{topic}.csv")).exists(), "{topic}.csv");
    }
    let metadata = std::fs::read_to_string(csv_dir.join("metadata.csv")).unwrap();
    assert!(
        metadata.contains("steady.recording,dropped_cycles,0\n")
            && metadata.contains(&format!("steady.recording,cycles,{last}\n"))
            && metadata.contains("steady.session,ended,DaemonShutDown\n"),
        "{metadata}"
    );

    // PNGs, with steady-lab's plotting.
    let png_dir = dir.join("png");
    steady_tests::run_ok(
        command("steadyctl")
            .args([
                "plot",
                file.to_str().unwrap(),
                "--out",
                png_dir.to_str().unwrap(),
            ])
            .env_remove("CARGO"),
    );
    for png in [
        "positions.png",
        "learning.png",
        "torques.png",
        "timing.png",
        "application.png",
    ] {
        let data = std::fs::read(png_dir.join(png)).unwrap();
        assert!(data.len() > 10_000, "{png}: {} bytes", data.len());
        assert_eq!(&data[..8], b"\x89PNG\r\n\x1a\n", "{png}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn record_export_and_plot_refuse_clearly() {
    let prefix = unique_prefix("record-none");
    let dir = std::env::temp_dir().join(format!("steady-record-{prefix}"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("none.mcap");
    let file_arg = file.to_str().unwrap();
    let one_line = |out: &std::process::Output| {
        assert_eq!(out.status.code(), Some(1));
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(err.lines().count(), 1, "{err}");
        err
    };

    let err = one_line(&steadyctl(&[
        "record", file_arg, "--wait", "0.5", "--prefix", &prefix,
    ]));
    assert!(
        err.contains("no cycles from steadyd") && err.contains(&prefix),
        "{err}"
    );

    std::fs::write(&file, b"not an mcap file at all").unwrap();
    let err = one_line(&steadyctl(&[
        "export",
        file_arg,
        "--csv",
        dir.to_str().unwrap(),
    ]));
    assert!(err.contains("not a readable MCAP file"), "{err}");
    // An existing file is never overwritten without --force.
    let err = one_line(&steadyctl(&[
        "record", file_arg, "--wait", "0.5", "--prefix", &prefix,
    ]));
    assert!(err.contains("exists: refused (give --force"), "{err}");
    assert_eq!(std::fs::read(&file).unwrap(), b"not an mcap file at all");
    let missing = dir.join("missing.mcap");
    let err = one_line(&steadyctl(&[
        "plot",
        missing.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]));
    assert!(
        err.contains("cannot read") && err.contains("missing.mcap"),
        "{err}"
    );

    let err = one_line(&steadyctl(&[
        "record", file_arg, "--for", "0", "--prefix", &prefix,
    ]));
    assert!(err.contains("--for 0 is out of range"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
