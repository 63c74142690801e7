//! The live view (`zfd::live::LiveServer`, `zfd simulate --live`): hostile
//! input (bad addresses, a port in use: typed errors, one line and exit 2,
//! no file left), the protocol as a tungstenite client sees it, and a
//! client that does not read (its messages dropped and counted, the sender
//! never waiting). The independent client's tests are in
//! tests/python/test_live_view.py.
#![cfg(feature = "live")]

use std::net::{TcpListener, TcpStream};
use std::process::Command;
use std::time::{Duration, Instant};

use tungstenite::client::IntoClientRequest;
use tungstenite::http::HeaderValue;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};
use zfd::live::{LiveChannel, LiveError, LiveServer, SUBPROTOCOL};
use zfd::{LogError, LogOptions, McapLogger, RunInfo};

fn zfd(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_zfd"))
        .args(args)
        .output()
        .expect("runs")
}

fn channels() -> Vec<LiveChannel> {
    vec![
        LiveChannel {
            topic: "/joint_states".into(),
            message_encoding: "json".into(),
            schema_name: "zfd.JointStates".into(),
            schema_encoding: "jsonschema".into(),
            schema: br#"{"type":"object"}"#.to_vec(),
        },
        LiveChannel {
            topic: "/binary".into(),
            message_encoding: "protobuf".into(),
            schema_name: "x.Y".into(),
            schema_encoding: "protobuf".into(),
            schema: vec![0, 1, 2, 250, 255],
        },
    ]
}

type Client = WebSocket<MaybeTlsStream<TcpStream>>;

/// A client of `server` that offers the subprotocol; the handshake done.
fn client(server: &LiveServer) -> Client {
    let url = format!("ws://{}", server.local_addr());
    let mut req = url.into_client_request().unwrap();
    req.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        HeaderValue::from_static(SUBPROTOCOL),
    );
    let (ws, resp) = tungstenite::connect(req).unwrap();
    assert_eq!(resp.headers()["Sec-WebSocket-Protocol"], SUBPROTOCOL);
    ws
}

fn text(ws: &mut Client) -> serde_json::Value {
    match ws.read().unwrap() {
        Message::Text(t) => serde_json::from_str(t.as_str()).unwrap(),
        other => panic!("expected text, got {other:?}"),
    }
}

fn subscribe(ws: &mut Client, sub: u32, channel: u64) {
    let req = serde_json::json!({"op": "subscribe", "subscriptions": [{"id": sub, "channelId": channel}]});
    ws.send(Message::text(req.to_string())).unwrap();
}

fn read_timeout(ws: &Client, t: Duration) {
    match ws.get_ref() {
        MaybeTlsStream::Plain(s) => s.set_read_timeout(Some(t)).unwrap(),
        _ => unreachable!("no TLS"),
    }
}

/// Until `server` sees one client (the handshake is done before).
fn wait_connected(server: &LiveServer) {
    assert!(server.wait_for_client(Duration::from_secs(10)));
}

#[test]
fn bad_addresses_are_typed_errors() {
    for addr in [
        "",
        "nonsense",
        ":8765",
        "127.0.0.1",
        "127.0.0.1:99999",
        "127.0.0.1:-1",
        "127.0.0.1:port",
        "[::1:8765",
    ] {
        match LiveServer::start(addr, &channels()) {
            Err(LiveError::BadAddress { addr: a, .. }) => assert_eq!(a, addr),
            other => panic!("{addr:?}: {other:?}"),
        }
    }
}

#[test]
fn a_port_in_use_is_a_typed_error_and_leaves_no_file() {
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    match LiveServer::start(&addr, &channels()) {
        Err(e @ LiveError::AddressInUse { .. }) => {
            assert!(e.to_string().contains("is in use"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let robot = zfd_core::Robot::paper_arm();
    let r = McapLogger::create_live(
        Some(&path),
        &addr,
        &robot,
        &RunInfo::default(),
        LogOptions::default(),
    );
    assert!(matches!(
        r,
        Err(LogError::Live(LiveError::AddressInUse { .. }))
    ));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn the_cli_says_one_line_and_exits_2() {
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let in_use = taken.local_addr().unwrap().to_string();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.mcap");
    let out = out.to_str().unwrap();
    let cases: [(&[&str], &str); 4] = [
        (&["--live", &in_use, "--out", out], "is in use"),
        (&["--live", "localhost", "--out", out], "no port"),
        (
            &["--live", "127.0.0.1:0", "--live-wait", "-1"],
            "--live-wait -1",
        ),
        (&["--live-wait", "1"], "--live"),
    ];
    for (args, says) in cases {
        let mut all = vec!["simulate", "--duration", "0.01"];
        all.extend_from_slice(args);
        let o = zfd(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.starts_with("zfd: error: ") && err.contains(says),
            "{args:?}: {err}"
        );
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn a_client_gets_the_channels_its_subscriptions_and_a_clean_close() {
    let server = LiveServer::start("127.0.0.1:0", &channels()).unwrap();
    assert_ne!(server.local_addr().port(), 0);
    server.latch(1, 0, b"latched");
    let mut ws = client(&server);
    assert_eq!(text(&mut ws)["op"], "serverInfo");
    let adv = text(&mut ws);
    assert_eq!(adv["op"], "advertise");
    let ch = adv["channels"].as_array().unwrap();
    assert_eq!(ch.len(), 2);
    assert_eq!(ch[0]["topic"], "/joint_states");
    assert_eq!(ch[0]["schemaName"], "zfd.JointStates");
    assert_eq!(ch[0]["schema"], r#"{"type":"object"}"#);
    // binary schemas go base64-encoded
    assert_eq!(ch[1]["schemaEncoding"], "protobuf");
    assert_eq!(ch[1]["schema"], "AAEC+v8=");
    wait_connected(&server);
    // the latched message comes on subscribing
    subscribe(&mut ws, 9, 1);
    let frame = ws.read().unwrap().into_data();
    assert_eq!(frame[0], 1);
    assert_eq!(&frame[1..5], &9u32.to_le_bytes());
    assert_eq!(&frame[5..13], &0u64.to_le_bytes());
    assert_eq!(&frame[13..], b"latched");
    // messages of channel 0 once subscribed (the subscription is the
    // client thread's: send until it has taken it)
    subscribe(&mut ws, 5, 0);
    read_timeout(&ws, Duration::from_millis(20));
    let end = Instant::now() + Duration::from_secs(10);
    let frame = loop {
        assert!(Instant::now() < end, "no message");
        server.send(0, 1_234_567_890, b"{\"a\":1}");
        server.send(7, 1, b"no such channel: ignored");
        if let Ok(m) = ws.read() {
            break m.into_data();
        }
    };
    assert_eq!(frame[0], 1);
    assert_eq!(&frame[1..5], &5u32.to_le_bytes());
    assert_eq!(&frame[5..13], &1_234_567_890u64.to_le_bytes());
    assert_eq!(&frame[13..], b"{\"a\":1}");
    // garbage and unknown operations are ignored
    ws.send(Message::text("{not json")).unwrap();
    ws.send(Message::text(r#"{"op":"advertise","channels":7}"#))
        .unwrap();
    ws.send(Message::Binary(vec![1, 2, 3].into())).unwrap();
    let stats = server.close();
    assert_eq!(stats.clients, 1);
    assert_eq!(stats.dropped, 0);
    // the close: what was queued, then a close frame with code 1000
    read_timeout(&ws, Duration::from_secs(10));
    loop {
        match ws.read() {
            Ok(Message::Close(Some(f))) => {
                assert_eq!(u16::from(f.code), 1000);
                break;
            }
            Ok(Message::Binary(_)) => {}
            other => panic!("{other:?}"),
        }
    }
    assert_eq!(server.clients(), 0);
}

#[test]
fn a_client_without_the_subprotocol_is_refused() {
    let server = LiveServer::start("127.0.0.1:0", &channels()).unwrap();
    let url = format!("ws://{}", server.local_addr());
    match tungstenite::connect(url) {
        Err(tungstenite::Error::Http(resp)) => assert_eq!(resp.status(), 400),
        other => panic!("{:?}", other.map(|_| ())),
    }
    assert_eq!(server.clients(), 0);
}

#[test]
fn a_client_that_does_not_read_loses_messages_and_never_stalls_the_sender() {
    let server = LiveServer::start("127.0.0.1:0", &channels()).unwrap();
    let mut ws = client(&server);
    text(&mut ws);
    text(&mut ws);
    subscribe(&mut ws, 1, 0);
    wait_connected(&server);
    // until its subscription is taken, then far more than its queue and
    // the sockets' buffers hold, without reading
    let payload = vec![b'x'; 1000];
    let end = Instant::now() + Duration::from_secs(10);
    let mut sent = 0u64;
    let mut slowest = Duration::ZERO;
    while server.dropped() == 0 || sent < 200_000 {
        assert!(Instant::now() < end, "nothing dropped after {sent} sends");
        let t = Instant::now();
        server.send(0, sent, &payload);
        slowest = slowest.max(t.elapsed());
        sent += 1;
    }
    assert!(
        slowest < Duration::from_millis(50),
        "a send took {slowest:?}"
    );
    let t = Instant::now();
    let stats = server.close();
    assert!(stats.dropped > 0 && stats.dropped < sent, "{stats:?}");
    // the close waits for the stalled client's write timeout, at most
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
    drop(ws);
}
