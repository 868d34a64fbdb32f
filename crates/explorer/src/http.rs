//! The explorer's HTTP server: the page's three static files, embedded in the binary, and two
//! JSON answers read from the [`TeamView`]. HTTP/1.1 on std's TCP, one short-lived thread per
//! connection, `Connection: close` after each answer.
//!
//! What a browser is allowed: the page sets a Content-Security-Policy that lets it load only
//! its own script and style and fetch only its own origin (no inline script, no frame), and
//! the page writes every text it shows through `textContent` (docs/VIEWING.md). A request whose
//! `Host` is not this server's address (or `localhost`) is refused, so that a page of another
//! site cannot read a loopback explorer through a DNS name it points at 127.0.0.1.
//!
//! Bounds: [`CONNECTIONS_MAX`] connections at once (more are closed at once), a request head of
//! [`REQUEST_HEAD_BYTES_MAX`], [`IO_TIMEOUT`] to read it and to write the answer.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use serde_json::json;

use crate::error::ExplorerError;
use crate::watch::{Shared, lock, unix_ms};

/// Connections served at once.
pub const CONNECTIONS_MAX: usize = 32;
/// Largest request head (request line and headers) read.
pub const REQUEST_HEAD_BYTES_MAX: usize = 8 * 1024;
/// How long a connection may take to send its request, and to take the answer.
pub const IO_TIMEOUT: Duration = Duration::from_secs(5);

const INDEX_HTML: &str = include_str!("../static/index.html");
const APP_JS: &str = include_str!("../static/app.js");
const STYLE_CSS: &str = include_str!("../static/style.css");

const CSP: &str = "default-src 'none'; script-src 'self'; style-src 'self'; connect-src 'self'; \
                   img-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

/// A running server; it serves until the process ends.
pub struct Server {
    addr: SocketAddr,
}

impl Server {
    /// Listens on `listen` (`IP:PORT`) and serves `shared` from a thread of its own.
    pub fn start(listen: &str, shared: Shared) -> Result<Server, ExplorerError> {
        let cannot = |reason: String| ExplorerError::Listen {
            addr: listen.to_string(),
            reason,
        };
        let parsed: SocketAddr = listen
            .parse()
            .map_err(|_| cannot("not an IP:PORT address".to_string()))?;
        let listener = TcpListener::bind(parsed).map_err(|e| cannot(e.to_string()))?;
        let addr = listener.local_addr().map_err(|e| cannot(e.to_string()))?;
        let active = Arc::new(AtomicUsize::new(0));
        std::thread::Builder::new()
            .name("explorer-http".into())
            .spawn(move || accept_loop(&listener, addr, &shared, &active))
            .map_err(|e| cannot(e.to_string()))?;
        Ok(Server { addr })
    }

    pub fn addr(&self) -> SocketAddr {
        self.addr
    }
}

fn accept_loop(
    listener: &TcpListener,
    addr: SocketAddr,
    shared: &Shared,
    active: &Arc<AtomicUsize>,
) {
    for stream in listener.incoming() {
        let Ok(stream) = stream else { continue };
        if active.fetch_add(1, Ordering::SeqCst) >= CONNECTIONS_MAX {
            active.fetch_sub(1, Ordering::SeqCst);
            drop(stream);
            continue;
        }
        let (shared, done) = (Arc::clone(shared), Arc::clone(active));
        let spawned = std::thread::Builder::new()
            .name("explorer-conn".into())
            .spawn(move || {
                serve(stream, addr, &shared);
                done.fetch_sub(1, Ordering::SeqCst);
            });
        if spawned.is_err() {
            // The closure (and its count) went with the failed spawn.
            active.fetch_sub(1, Ordering::SeqCst);
        }
    }
}

/// One answer: status, content type, body.
pub struct Answer {
    pub status: u16,
    pub content_type: &'static str,
    pub body: Vec<u8>,
}

fn text(status: u16, body: &str) -> Answer {
    Answer {
        status,
        content_type: "text/plain; charset=utf-8",
        body: body.as_bytes().to_vec(),
    }
}

fn json_answer(status: u16, value: &serde_json::Value) -> Answer {
    Answer {
        status,
        content_type: "application/json",
        body: value.to_string().into_bytes(),
    }
}

fn serve(mut stream: TcpStream, addr: SocketAddr, shared: &Shared) {
    let _ = stream.set_read_timeout(Some(IO_TIMEOUT));
    let _ = stream.set_write_timeout(Some(IO_TIMEOUT));
    let answer = match read_head(&mut stream) {
        Ok(head) => route(&head, addr, shared),
        Err(answer) => answer,
    };
    let _ = write_answer(&mut stream, &answer);
}

/// The request head, up to the blank line, or the answer that refuses it.
fn read_head(stream: &mut TcpStream) -> Result<String, Answer> {
    let mut head = Vec::with_capacity(1024);
    let mut buffer = [0u8; 2048];
    loop {
        if head.windows(4).any(|w| w == b"\r\n\r\n") {
            break;
        }
        if head.len() >= REQUEST_HEAD_BYTES_MAX {
            return Err(text(431, "request head too large\n"));
        }
        let n = stream
            .read(&mut buffer)
            .map_err(|_| text(408, "request timed out\n"))?;
        if n == 0 {
            return Err(text(400, "request ended early\n"));
        }
        head.extend_from_slice(buffer.get(..n).unwrap_or_default());
    }
    String::from_utf8(head).map_err(|_| text(400, "request head is not UTF-8\n"))
}

/// Whether `host` (a Host header) names this server: its own address, or `localhost` /
/// `127.0.0.1` / `[::1]` with its port when it listens on loopback.
pub fn host_allowed(host: &str, addr: SocketAddr) -> bool {
    let port = addr.port();
    if host == addr.to_string() {
        return true;
    }
    addr.ip().is_loopback()
        && [
            format!("localhost:{port}"),
            format!("127.0.0.1:{port}"),
            format!("[::1]:{port}"),
        ]
        .iter()
        .any(|h| h == host)
        || addr.ip().is_unspecified() && host.ends_with(&format!(":{port}"))
}

/// The answer to one request head (pure but for reading the view).
pub fn route(head: &str, addr: SocketAddr, shared: &Shared) -> Answer {
    let mut lines = head.split("\r\n");
    let request_line = lines.next().unwrap_or_default();
    let mut parts = request_line.split(' ');
    let (method, target, version) = (parts.next(), parts.next(), parts.next());
    let (Some(method), Some(target), Some(version)) = (method, target, version) else {
        return text(400, "bad request line\n");
    };
    if !version.starts_with("HTTP/1.") {
        return text(505, "HTTP/1.x only\n");
    }
    let host = lines
        .filter_map(|line| line.split_once(':'))
        .find(|(name, _)| name.trim().eq_ignore_ascii_case("host"))
        .map(|(_, value)| value.trim());
    if !host.is_some_and(|h| host_allowed(h, addr)) {
        return text(421, "Host does not name this explorer\n");
    }
    if method != "GET" {
        return text(405, "GET only\n");
    }
    let path = target.split('?').next().unwrap_or_default();
    match path {
        "/" | "/index.html" => Answer {
            status: 200,
            content_type: "text/html; charset=utf-8",
            body: INDEX_HTML.as_bytes().to_vec(),
        },
        "/app.js" => Answer {
            status: 200,
            content_type: "text/javascript; charset=utf-8",
            body: APP_JS.as_bytes().to_vec(),
        },
        "/style.css" => Answer {
            status: 200,
            content_type: "text/css; charset=utf-8",
            body: STYLE_CSS.as_bytes().to_vec(),
        },
        "/api/view" => json_answer(200, &lock(shared).view_json(unix_ms())),
        _ => match path.strip_prefix("/api/block/") {
            Some(h) => match h.parse::<u64>() {
                Ok(height) => match lock(shared).block_json(height) {
                    Some(block) => json_answer(200, &block),
                    None => json_answer(
                        404,
                        &json!({"error": "not_held", "height": height,
                                "message": "the explorer did not hear this block final, or let it go"}),
                    ),
                },
                Err(_) => json_answer(
                    400,
                    &json!({"error": "bad_request", "message": "height is not a number"}),
                ),
            },
            None => text(404, "not found\n"),
        },
    }
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        421 => "Misdirected Request",
        431 => "Request Header Fields Too Large",
        505 => "HTTP Version Not Supported",
        _ => "Error",
    }
}

fn write_answer(stream: &mut TcpStream, answer: &Answer) -> std::io::Result<()> {
    let head = format!(
        "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-store\r\n\
         X-Content-Type-Options: nosniff\r\nReferrer-Policy: no-referrer\r\n\
         Content-Security-Policy: {CSP}\r\nConnection: close\r\n\r\n",
        answer.status,
        reason(answer.status),
        answer.content_type,
        answer.body.len()
    );
    stream.write_all(head.as_bytes())?;
    stream.write_all(&answer.body)?;
    stream.flush()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::team::TeamView;
    use std::sync::Mutex;

    fn shared() -> Shared {
        Arc::new(Mutex::new(TeamView::new("t")))
    }

    #[test]
    fn routes_refuse_foreign_hosts_and_other_methods() {
        let addr: SocketAddr = "127.0.0.1:8080".parse().unwrap();
        let s = shared();
        let get = |target: &str, host: &str| {
            route(
                &format!("GET {target} HTTP/1.1\r\nHost: {host}\r\n\r\n"),
                addr,
                &s,
            )
            .status
        };
        assert_eq!(get("/", "127.0.0.1:8080"), 200);
        assert_eq!(get("/", "localhost:8080"), 200);
        assert_eq!(get("/app.js", "127.0.0.1:8080"), 200);
        assert_eq!(get("/api/view", "127.0.0.1:8080"), 200);
        assert_eq!(get("/api/block/3", "127.0.0.1:8080"), 404);
        assert_eq!(get("/api/block/x", "127.0.0.1:8080"), 400);
        assert_eq!(get("/nope", "127.0.0.1:8080"), 404);
        assert_eq!(get("/", "evil.example:8080"), 421);
        assert_eq!(get("/", "localhost:9999"), 421);
        let post = route("POST / HTTP/1.1\r\nHost: 127.0.0.1:8080\r\n\r\n", addr, &s);
        assert_eq!(post.status, 405);
        assert_eq!(route("GET /\r\n\r\n", addr, &s).status, 400);
        assert_eq!(route("GET / HTTP/1.1\r\n\r\n", addr, &s).status, 421);
    }

    #[test]
    fn the_page_never_writes_html_from_data() {
        // Everything shown goes through textContent or attributes; no HTML sink in the script.
        for sink in [
            "innerHTML",
            "outerHTML",
            "insertAdjacentHTML",
            "document.write",
            "eval(",
        ] {
            assert!(!APP_JS.contains(sink), "app.js uses {sink}");
        }
        assert!(
            !INDEX_HTML.contains("<script>"),
            "inline script in index.html"
        );
    }
}
