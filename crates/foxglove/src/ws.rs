//! A Foxglove WebSocket server (ws-protocol v1, subprotocol `foxglove.websocket.v1`): what
//! `navchain sim --live` and `navchain node` serve so that Foxglove connects to a running
//! simulation or team.
//!
//! The part of the protocol served (docs/VIEWING.md, "The live protocol"):
//! - the handshake must offer the subprotocol `foxglove.websocket.v1`; the server selects it
//!   (a client that does not offer it gets HTTP 400);
//! - on connect the server sends `serverInfo` (no optional capabilities) and one `advertise`
//!   of every channel of [`Topic::ALL`], ids 1.. in that order, encoding `json`, schema
//!   encoding `jsonschema`;
//! - the client sends `subscribe` / `unsubscribe` (other ops get a `status` warning);
//! - each message of a subscribed channel goes out as a binary Message Data frame: opcode
//!   0x01, the subscription id (u32 LE), the message time in ns (u64 LE), the JSON payload.
//!   On subscribe, the channel's latest message (the world is sent once) goes out at once, so
//!   a client that connects mid-run sees the whole map.
//!
//! Bounds: [`CLIENTS_MAX`] clients at once (more are refused), client frames of at most
//! [`CLIENT_FRAME_MAX`] bytes, [`SUBSCRIPTIONS_MAX`] subscriptions per client, and a queue of
//! [`QUEUE_MAX`] messages per client (a client that falls behind loses messages, never the
//! run). One thread accepts, one thread per client; the run only queues.

use std::collections::BTreeMap;
use std::io::ErrorKind;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::Duration;

use serde_json::{Value, json};
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Message as WsMessage, WebSocket};

use crate::FoxgloveError;
use crate::scene::{Message, Topic};

/// The WebSocket subprotocol of Foxglove's protocol v1.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// Clients served at once.
pub const CLIENTS_MAX: usize = 16;
/// Largest frame a client may send, bytes.
pub const CLIENT_FRAME_MAX: usize = 64 * 1024;
/// Subscriptions one client may hold.
pub const SUBSCRIPTIONS_MAX: usize = 64;
/// Messages queued per client before the newest are dropped.
pub const QUEUE_MAX: usize = 4096;
/// How long a client thread waits for a client frame before sending what is queued.
const POLL: Duration = Duration::from_millis(20);

/// A channel id on the wire (1-based position in [`Topic::ALL`]).
pub fn channel_id(topic: Topic) -> u32 {
    Topic::ALL
        .iter()
        .position(|t| *t == topic)
        .map_or(0, |i| i as u32 + 1)
}

fn topic_of(channel: u64) -> Option<Topic> {
    let index = usize::try_from(channel).ok()?.checked_sub(1)?;
    Topic::ALL.get(index).copied()
}

/// The `advertise` message of every channel.
pub fn advertise() -> Value {
    let channels: Vec<Value> = Topic::ALL
        .iter()
        .map(|t| {
            json!({
                "id": channel_id(*t), "topic": t.topic(), "encoding": "json",
                "schemaName": t.schema_name(), "schema": t.schema(), "schemaEncoding": "jsonschema",
            })
        })
        .collect();
    json!({"op": "advertise", "channels": channels})
}

struct Shared {
    clients: Vec<SyncSender<Arc<Message>>>,
    /// The latest message of each channel, for a new subscriber.
    latest: BTreeMap<Topic, Arc<Message>>,
}

/// A running server: [`Server::publish`] sends a message to every subscriber.
pub struct Server {
    addr: SocketAddr,
    shared: Arc<Mutex<Shared>>,
    stop: Arc<AtomicBool>,
}

impl Server {
    /// Listens on `addr` (e.g. `127.0.0.1:8765`; port 0 picks one) and serves in threads.
    pub fn start(addr: &str, name: &str) -> Result<Server, FoxgloveError> {
        let fail = |e: std::io::Error| FoxgloveError::Listen {
            addr: addr.to_string(),
            reason: e.to_string(),
        };
        let listener = TcpListener::bind(addr).map_err(fail)?;
        let local = listener.local_addr().map_err(fail)?;
        let shared = Arc::new(Mutex::new(Shared {
            clients: Vec::new(),
            latest: BTreeMap::new(),
        }));
        let stop = Arc::new(AtomicBool::new(false));
        let server_info = json!({
            "op": "serverInfo", "name": name, "capabilities": [], "supportedEncodings": [],
            "metadata": {"navchain": env!("CARGO_PKG_VERSION")},
            "sessionId": crate::scene::unix_ns().to_string(),
        })
        .to_string();
        let (accept_shared, accept_stop) = (shared.clone(), stop.clone());
        thread::Builder::new()
            .name("foxglove-accept".into())
            .spawn(move || accept_loop(listener, accept_shared, accept_stop, server_info))
            .map_err(fail)?;
        Ok(Server {
            addr: local,
            shared,
            stop,
        })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.shared.lock().map_or(0, |s| s.clients.len())
    }

    /// Queues `message` for every client (those subscribed to its channel send it).
    pub fn publish(&self, message: Message) {
        let message = Arc::new(message);
        if let Ok(mut shared) = self.shared.lock() {
            shared.latest.insert(message.topic, message.clone());
            shared
                .clients
                .retain(|client| match client.try_send(message.clone()) {
                    Ok(()) | Err(TrySendError::Full(_)) => true,
                    Err(TrySendError::Disconnected(_)) => false,
                });
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        // Wake the accept loop so it sees the stop.
        let _ = TcpStream::connect_timeout(&self.addr, Duration::from_millis(200));
    }
}

fn accept_loop(
    listener: TcpListener,
    shared: Arc<Mutex<Shared>>,
    stop: Arc<AtomicBool>,
    server_info: String,
) {
    for stream in listener.incoming() {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        let Ok(stream) = stream else { continue };
        let (sender, receiver) = sync_channel(QUEUE_MAX);
        let latest = match shared.lock() {
            Ok(mut s) if s.clients.len() < CLIENTS_MAX => {
                s.clients.push(sender);
                s.latest.clone()
            }
            _ => continue, // Too many clients: the stream drops, the connection closes.
        };
        let (info, client_stop) = (server_info.clone(), stop.clone());
        let _ = thread::Builder::new()
            .name("foxglove-client".into())
            .spawn(move || {
                let _ = serve_client(stream, &info, latest, receiver, &client_stop);
            });
    }
}

fn handshake(request: &Request, mut response: Response) -> Result<Response, ErrorResponse> {
    let offered = request
        .headers()
        .get_all("Sec-WebSocket-Protocol")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|p| p.trim() == SUBPROTOCOL);
    if !offered {
        let mut refuse = ErrorResponse::new(Some(format!(
            "navchain: this server speaks only the WebSocket subprotocol {SUBPROTOCOL}"
        )));
        *refuse.status_mut() = tungstenite::http::StatusCode::BAD_REQUEST;
        return Err(refuse);
    }
    if let Ok(value) = SUBPROTOCOL.parse() {
        response
            .headers_mut()
            .insert("Sec-WebSocket-Protocol", value);
    }
    Ok(response)
}

fn status(level: u8, message: &str) -> WsMessage {
    WsMessage::text(json!({"op": "status", "level": level, "message": message}).to_string())
}

/// One client: handshake, serverInfo, advertise, then subscriptions in and data out.
fn serve_client(
    stream: TcpStream,
    server_info: &str,
    mut latest: BTreeMap<Topic, Arc<Message>>,
    queue: Receiver<Arc<Message>>,
    stop: &AtomicBool,
) -> Result<(), tungstenite::Error> {
    stream.set_read_timeout(Some(Duration::from_secs(10)))?;
    let config = WebSocketConfig::default()
        .max_message_size(Some(CLIENT_FRAME_MAX))
        .max_frame_size(Some(CLIENT_FRAME_MAX));
    let mut ws: WebSocket<TcpStream> =
        match tungstenite::accept_hdr_with_config(stream, handshake, Some(config)) {
            Ok(ws) => ws,
            Err(_) => return Ok(()),
        };
    ws.get_ref().set_read_timeout(Some(POLL))?;
    ws.send(WsMessage::text(server_info.to_string()))?;
    ws.send(WsMessage::text(advertise().to_string()))?;
    // subscription id -> channel, and channel -> subscription id.
    let mut by_channel: BTreeMap<Topic, u32> = BTreeMap::new();
    loop {
        if stop.load(Ordering::Relaxed) {
            let _ = ws.close(None);
            return Ok(());
        }
        match ws.read() {
            Ok(WsMessage::Text(text)) => {
                for reply in client_op(text.as_str(), &mut by_channel) {
                    match reply {
                        Reply::Status(level, message) => ws.send(status(level, &message))?,
                        Reply::Latest(topic) => {
                            if let (Some(m), Some(&id)) =
                                (latest.get(&topic), by_channel.get(&topic))
                            {
                                ws.send(data_frame(id, m))?;
                            }
                        }
                    }
                }
            }
            Ok(WsMessage::Binary(_)) => ws.send(status(
                1,
                "navchain: client publishing is not supported (no clientPublish capability)",
            ))?,
            Ok(WsMessage::Close(_)) => return Ok(()),
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => {
                return Ok(());
            }
            Err(e) => return Err(e),
        }
        let mut sent = false;
        while let Ok(message) = queue.try_recv() {
            if let Some(&id) = by_channel.get(&message.topic) {
                ws.write(data_frame(id, &message))?;
                sent = true;
            }
            latest.insert(message.topic, message);
        }
        if sent {
            ws.flush()?;
        }
    }
}

enum Reply {
    Status(u8, String),
    /// Send this channel's latest message (just subscribed).
    Latest(Topic),
}

/// What a client's text frame asks; bad input gets a status line, never an error.
fn client_op(text: &str, by_channel: &mut BTreeMap<Topic, u32>) -> Vec<Reply> {
    let bad = |why: String| vec![Reply::Status(2, format!("navchain: {why}"))];
    let Ok(value) = serde_json::from_str::<Value>(text) else {
        return bad("a client message is not JSON".into());
    };
    match value.get("op").and_then(Value::as_str) {
        Some("subscribe") => {
            let Some(list) = value.get("subscriptions").and_then(Value::as_array) else {
                return bad("subscribe without a subscriptions array".into());
            };
            let mut replies = Vec::new();
            for s in list {
                let id = s.get("id").and_then(Value::as_u64);
                let channel = s.get("channelId").and_then(Value::as_u64);
                let (Some(id), Some(channel)) = (id, channel) else {
                    replies.push(Reply::Status(
                        2,
                        "navchain: a subscription needs integer id and channelId".into(),
                    ));
                    continue;
                };
                let Some(topic) = topic_of(channel) else {
                    replies.push(Reply::Status(2, format!("navchain: no channel {channel}")));
                    continue;
                };
                let Ok(id) = u32::try_from(id) else {
                    replies.push(Reply::Status(
                        2,
                        format!("navchain: subscription id {id} is not a u32"),
                    ));
                    continue;
                };
                if by_channel.values().any(|&used| used == id) {
                    replies.push(Reply::Status(
                        2,
                        format!("navchain: subscription id {id} is in use"),
                    ));
                    continue;
                }
                if by_channel.len() >= SUBSCRIPTIONS_MAX {
                    replies.push(Reply::Status(
                        2,
                        format!("navchain: at most {SUBSCRIPTIONS_MAX} subscriptions"),
                    ));
                    continue;
                }
                by_channel.insert(topic, id);
                replies.push(Reply::Latest(topic));
            }
            replies
        }
        Some("unsubscribe") => {
            let ids: Vec<u64> = value
                .get("subscriptionIds")
                .and_then(Value::as_array)
                .map(|ids| ids.iter().filter_map(Value::as_u64).collect())
                .unwrap_or_default();
            by_channel.retain(|_, id| !ids.contains(&u64::from(*id)));
            Vec::new()
        }
        Some(op) => vec![Reply::Status(
            1,
            format!(
                "navchain: op {:?} is not supported",
                op.chars().take(40).collect::<String>()
            ),
        )],
        None => bad("a client message has no op".into()),
    }
}

/// A Message Data frame: 0x01, subscription id (u32 LE), time ns (u64 LE), JSON payload.
pub fn data_frame(subscription: u32, message: &Message) -> WsMessage {
    let payload = &message.json;
    let mut frame = Vec::with_capacity(13 + payload.len());
    frame.push(0x01);
    frame.extend_from_slice(&subscription.to_le_bytes());
    frame.extend_from_slice(&message.time_ns.to_le_bytes());
    frame.extend_from_slice(payload.as_bytes());
    WsMessage::binary(frame)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_layout_and_channel_ids() {
        let m = Message {
            topic: Topic::Log,
            time_ns: 0x0102_0304_0506_0708,
            json: json!({"a": 1}).to_string(),
        };
        let WsMessage::Binary(bytes) = data_frame(7, &m) else {
            panic!("not binary")
        };
        assert_eq!(bytes[0], 1);
        assert_eq!(&bytes[1..5], &7u32.to_le_bytes());
        assert_eq!(&bytes[5..13], &0x0102_0304_0506_0708u64.to_le_bytes());
        assert_eq!(&bytes[13..], br#"{"a":1}"#);
        for (i, t) in Topic::ALL.iter().enumerate() {
            assert_eq!(channel_id(*t), i as u32 + 1);
            assert_eq!(topic_of(i as u64 + 1), Some(*t));
        }
        assert_eq!(topic_of(0), None);
    }

    #[test]
    fn bad_client_ops_get_status_not_errors() {
        let mut subs = BTreeMap::new();
        for text in [
            "not json",
            "{}",
            r#"{"op":"subscribe"}"#,
            r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":99}]}"#,
            r#"{"op":"setParameters"}"#,
        ] {
            let replies = client_op(text, &mut subs);
            assert!(
                replies.iter().all(|r| matches!(r, Reply::Status(..))),
                "{text}"
            );
        }
        let ok = client_op(
            r#"{"op":"subscribe","subscriptions":[{"id":4,"channelId":2}]}"#,
            &mut subs,
        );
        assert!(matches!(ok.as_slice(), [Reply::Latest(Topic::SceneRobots)]));
        let again = client_op(
            r#"{"op":"subscribe","subscriptions":[{"id":4,"channelId":3}]}"#,
            &mut subs,
        );
        assert!(matches!(again.as_slice(), [Reply::Status(2, _)]));
        client_op(r#"{"op":"unsubscribe","subscriptionIds":[4]}"#, &mut subs);
        assert!(subs.is_empty());
    }
}
