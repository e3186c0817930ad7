//! The live Foxglove server speaks the Foxglove WebSocket protocol: a raw WebSocket client (no
//! library) negotiates `foxglove.sdk.v1`, sees the four channels advertised, subscribes to the
//! objects channel and receives a frame's points.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::time::{Duration, Instant};

use gpsort_ros::foxglove_out::OBJECTS_TOPIC;
use gpsort_ros::{LiveServer, Recording, SceneFrame, Selection, truth_labelling};

/// Read one server frame (unmasked): (opcode, payload).
fn read_frame(s: &mut TcpStream) -> (u8, Vec<u8>) {
    let mut h = [0u8; 2];
    s.read_exact(&mut h).unwrap();
    let len = match h[1] & 0x7f {
        126 => {
            let mut b = [0u8; 2];
            s.read_exact(&mut b).unwrap();
            u16::from_be_bytes(b) as usize
        }
        127 => {
            let mut b = [0u8; 8];
            s.read_exact(&mut b).unwrap();
            u64::from_be_bytes(b) as usize
        }
        n => n as usize,
    };
    let mut p = vec![0u8; len];
    s.read_exact(&mut p).unwrap();
    (h[0] & 0x0f, p)
}

/// Send a masked text frame, as a client must.
fn send_text(s: &mut TcpStream, text: &str) {
    let mask = [0x12u8, 0x34, 0x56, 0x78];
    let p = text.as_bytes();
    let mut f = vec![0x81u8];
    assert!(p.len() < 126);
    f.push(0x80 | p.len() as u8);
    f.extend_from_slice(&mask);
    f.extend(p.iter().enumerate().map(|(i, b)| b ^ mask[i % 4]));
    s.write_all(&f).unwrap();
}

#[test]
fn a_websocket_client_sees_channels_and_receives_points() {
    let server = LiveServer::start("127.0.0.1", 0).unwrap();
    let port = server.port();
    assert_ne!(port, 0);
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
         Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
    )
    .unwrap();
    let mut head = Vec::new();
    let mut b = [0u8; 1];
    while !head.ends_with(b"\r\n\r\n") {
        s.read_exact(&mut b).unwrap();
        head.push(b[0]);
    }
    let head = String::from_utf8_lossy(&head).to_lowercase();
    assert!(head.starts_with("http/1.1 101"), "{head}");
    assert!(
        head.contains("sec-websocket-protocol: foxglove.sdk.v1"),
        "{head}"
    );

    let mut channels = std::collections::HashMap::new();
    let start = Instant::now();
    while channels.len() < 4 {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "advertised: {channels:?}"
        );
        let (op, p) = read_frame(&mut s);
        if op != 1 {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&p).unwrap();
        if v["op"] == "advertise" {
            for c in v["channels"].as_array().unwrap() {
                channels.insert(
                    c["topic"].as_str().unwrap().to_owned(),
                    (
                        c["id"].as_u64().unwrap(),
                        c["schemaName"].as_str().unwrap().to_owned(),
                    ),
                );
            }
        }
    }
    assert_eq!(channels["/gpsort/scene"].1, "foxglove.SceneUpdate");
    assert_eq!(channels[OBJECTS_TOPIC].1, "foxglove.PointCloud");
    let id = channels[OBJECTS_TOPIC].0;
    send_text(
        &mut s,
        &format!(r#"{{"op":"subscribe","subscriptions":[{{"id":7,"channelId":{id}}}]}}"#),
    );

    let bag = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/ros/ros2_scene.mcap");
    let frame = Recording::open(
        &bag,
        &Selection {
            topic: Some("/camera/depth_registered/points".into()),
            range: None,
        },
    )
    .unwrap()
    .next()
    .unwrap()
    .unwrap();
    let labelling = truth_labelling(&frame.cloud);
    let points: usize = labelling.objects.iter().map(|o| o.indices.len()).sum();
    s.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let start = Instant::now();
    let payload = 'outer: loop {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "no message data arrived"
        );
        server
            .send(&SceneFrame {
                time_ns: 42,
                frame_id: &frame.header.frame_id,
                cloud: &frame.cloud,
                labelling: &labelling,
                step: None,
                table_colour: gpsort_show::palette::TABLE,
            })
            .unwrap();
        let mut h = [0u8; 1];
        while s.peek(&mut h).is_ok() {
            s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
            let (op, p) = read_frame(&mut s);
            if op == 2 && p[0] == 1 {
                break 'outer p;
            }
            s.set_read_timeout(Some(Duration::from_millis(200)))
                .unwrap();
        }
    };
    // Message data: opcode 1, subscription id, log time, the protobuf PointCloud.
    assert_eq!(u32::from_le_bytes(payload[1..5].try_into().unwrap()), 7);
    assert_eq!(u64::from_le_bytes(payload[5..13].try_into().unwrap()), 42);
    let body = payload.len() - 13;
    assert!(
        body >= 16 * points && body < 16 * points + 400,
        "{body} bytes for {points} points"
    );
    assert_eq!(server.clients(), 1);
}
