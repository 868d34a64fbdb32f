//! `navchain explorer` as a process: bad flags are one-line input errors (exit 2), the page and
//! its JSON are served with their security headers, a foreign Host is refused, and SIGTERM stops
//! it cleanly (exit 0). No team is needed: the explorer serves an empty view until it hears one.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::Duration;

fn navchain() -> Command {
    Command::new(env!("CARGO_BIN_EXE_navchain"))
}

fn get(addr: &str, path: &str, host: &str) -> String {
    let mut stream = TcpStream::connect(addr).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    write!(stream, "GET {path} HTTP/1.1\r\nHost: {host}\r\n\r\n").unwrap();
    let mut answer = String::new();
    stream.read_to_string(&mut answer).unwrap();
    answer
}

#[test]
fn bad_flags_are_input_errors() {
    for (args, expected) in [
        (
            vec!["--connect", "bogus"],
            "--connect bogus: not a Zenoh endpoint",
        ),
        (
            vec!["--connect", "tcp/127.0.0.1:1", "--listen", "nope"],
            "--listen nope: cannot listen: not an IP:PORT address",
        ),
        (
            vec!["--connect", "tcp/127.0.0.1:1", "--team", "a/b"],
            "--team a/b:",
        ),
    ] {
        let output = navchain().arg("explorer").args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
}

#[test]
fn the_page_is_served_on_loopback_with_its_headers_and_stops_on_sigterm() {
    let mut explorer = navchain()
        .args([
            "explorer",
            "--connect",
            "tcp/127.0.0.1:1",
            "--listen",
            "127.0.0.1:0",
        ])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(explorer.stderr.take().unwrap()).lines();
    let first = lines.next().unwrap().unwrap();
    let addr = first
        .strip_prefix("navchain explorer: http://")
        .and_then(|rest| rest.split('/').next())
        .unwrap_or_else(|| panic!("unexpected first line {first}"))
        .to_string();
    let page = get(&addr, "/", &addr);
    assert!(page.starts_with("HTTP/1.1 200"), "{page}");
    assert!(page.contains("Content-Security-Policy: default-src 'none'; script-src 'self'"));
    assert!(page.contains("<script src=\"/app.js\" defer></script>"));
    let view = get(&addr, "/api/view", &addr);
    let body = &view[view.find("\r\n\r\n").unwrap() + 4..];
    let json: serde_json::Value = serde_json::from_str(body).unwrap();
    assert_eq!(json["team"], "testnet");
    assert_eq!(json["robots"], serde_json::json!([]));
    assert_eq!(json["final_height"], serde_json::Value::Null);
    assert!(get(&addr, "/", "evil.example").starts_with("HTTP/1.1 421"));
    assert!(get(&addr, "/api/block/1", &addr).starts_with("HTTP/1.1 404"));
    let killed = Command::new("kill")
        .args(["-TERM", &explorer.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = explorer.wait().unwrap();
    assert_eq!(status.code(), Some(0));
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    assert_eq!(
        rest,
        vec!["navchain explorer: SIGTERM: stopped".to_string()]
    );
}
