//! `swarm serve` from outside a browser: what it refuses, what it serves, and how it stops.
//! The page itself is tested in a real browser by `tests/browser/live.mjs`.

use std::io::{BufRead, Read, Write};
use std::process::{Command, Stdio};

use crate::util::{TempDir, kill, root, stderr, swarm, swarm_ok};

fn scenario() -> String {
    root()
        .join("tests/browser/live_2b.ron")
        .display()
        .to_string()
}

#[test]
fn bad_targets_and_flags_exit_2_with_a_message() {
    let dir = TempDir::new("serve-bad");
    let missing = dir.join("missing.ron");
    let run = dir.join("run");
    swarm_ok([
        "--quiet",
        "run",
        &scenario(),
        "--out",
        run.to_str().unwrap(),
        "--steps",
        "3",
        "--no-frames",
    ]);
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec![missing.display().to_string()], "cannot read scenario"),
        (
            vec![scenario(), "--host".into(), "localhost:80".into()],
            "not an IP address",
        ),
        (vec![scenario(), "--set".into(), "steps=-1".into()], "steps"),
        (
            vec![run.display().to_string(), "--set".into(), "steps=5".into()],
            "is a run directory",
        ),
        (vec![dir.path().display().to_string()], "run.json"),
    ];
    for (args, why) in cases {
        let out = swarm(std::iter::once("serve".to_string()).chain(args.clone()));
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(why), "{args:?}: {}", stderr(&out));
    }
    // A port already taken is refused at once.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port().to_string();
    let out = swarm(["serve", &scenario(), "--port", &port]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("cannot listen"), "{}", stderr(&out));
}

/// A GET of `path` from the server at `addr`: the status line and the body.
fn get(addr: &str, path: &str) -> (String, String) {
    let mut stream = std::net::TcpStream::connect(addr).unwrap();
    write!(
        stream,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut text = String::new();
    stream.read_to_string(&mut text).unwrap();
    let status = text.lines().next().unwrap_or_default().to_string();
    let body = text
        .split("\r\n\r\n")
        .nth(1)
        .unwrap_or_default()
        .to_string();
    (status, body)
}

#[test]
fn it_serves_its_page_and_nothing_else_and_stops_on_ctrl_c() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(["serve", &scenario(), "--port", "0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.as_mut().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .split("http://")
        .nth(1)
        .and_then(|rest| rest.split('/').next())
        .unwrap_or_else(|| panic!("no address in {line:?}"))
        .to_string();
    assert!(
        addr.starts_with("127.0.0.1:"),
        "binds to loopback by default: {addr}"
    );
    let (status, body) = get(&addr, "/");
    assert!(status.contains("200"), "{status}");
    assert!(
        body.contains("<canvas") && body.contains("WebSocket"),
        "the page"
    );
    assert!(
        !body.contains("http://") && !body.contains("https://"),
        "the page fetches nothing from elsewhere"
    );
    for path in ["/scenario.ron", "/../Cargo.toml", "/ws/../etc/passwd"] {
        let (status, _) = get(&addr, path);
        assert!(status.contains("404"), "{path}: {status}");
    }
    let (status, _) = get(&addr, "/ws");
    assert!(
        !status.contains("200"),
        "a plain GET of /ws is no WebSocket: {status}"
    );
    kill(&child, "-INT");
    let code = child.wait().unwrap();
    assert!(code.success(), "Ctrl-C stops it cleanly: {code:?}");
}
