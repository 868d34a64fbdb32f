//! Helpers for loopback tests: free ports, explicit endpoints, scouting off, a toy envelope.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::net::TcpListener;
use std::time::{Duration, Instant};

use navchain_net::{Inbound, NetConfig, Reject, Transport};

/// Team used by the tests.
pub const TEAM: &str = "testteam";
/// How long a test waits for Zenoh to connect and propagate declarations.
pub const SETTLE_TIMEOUT: Duration = Duration::from_secs(15);

/// A TCP port that was free a moment ago on 127.0.0.1.
pub fn free_port() -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    listener.local_addr().unwrap().port()
}

pub fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// A peer config on loopback: listens on its own port, connects to `connect`, no scouting at
/// all (gossip off too), so the test sees exactly the links it asked for.
pub fn loopback_config(robot: &str, port: u16, connect: &[u16]) -> NetConfig {
    let mut config = NetConfig::new(TEAM, robot)
        .listen([endpoint(port)])
        .connect(connect.iter().map(|p| endpoint(*p)));
    config.gossip_scouting = false;
    config
}

/// Two transports, `b` connected to `a`.
pub async fn pair() -> (Transport, Transport) {
    let port_a = free_port();
    let port_b = free_port();
    let a = Transport::open(loopback_config("ra", port_a, &[]))
        .await
        .unwrap();
    let b = Transport::open(loopback_config("rb", port_b, &[port_a]))
        .await
        .unwrap();
    (a, b)
}

/// Two transports, `b` connected to `a`, with every one of `b`'s message bounds at `bound`
/// bytes and each of its inbound queues holding at most `queue_bytes` payload bytes.
pub async fn pair_with_small_receiver(bound: usize, queue_bytes: usize) -> (Transport, Transport) {
    let port_a = free_port();
    let port_b = free_port();
    let a = Transport::open(loopback_config("ra", port_a, &[]))
        .await
        .unwrap();
    let mut config = loopback_config("rb", port_b, &[port_a]);
    config.limits.consensus_bytes_max = bound;
    config.limits.tx_bytes_max = bound;
    config.limits.telemetry_bytes_max = bound;
    config.limits.inbound_queue_bytes_max = queue_bytes;
    let b = Transport::open(config).await.unwrap();
    (a, b)
}

/// The toy envelope the tests use in place of the ledger's: `NV` + version 1 + team byte.
pub const TOY_TEAM_BYTE: u8 = b'T';

pub fn toy_encode(body: &[u8]) -> Vec<u8> {
    let mut bytes = vec![b'N', b'V', 1, TOY_TEAM_BYTE];
    bytes.extend_from_slice(body);
    bytes
}

pub fn toy_decode(bytes: &[u8]) -> Result<Vec<u8>, Reject> {
    match bytes {
        [b'N', b'V', 1, team, body @ ..] => {
            if *team == TOY_TEAM_BYTE {
                Ok(body.to_vec())
            } else {
                Err(Reject::WrongTeam)
            }
        }
        _ => Err(Reject::Malformed),
    }
}

/// Repeats `send` every 100 ms until `inbound` yields a message (Zenoh declarations propagate
/// asynchronously after a link comes up), then returns it.
pub async fn send_until_received<M, F, Fut>(
    inbound: &mut Inbound<M>,
    mut send: F,
) -> navchain_net::Received<M>
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = ()>,
{
    let start = Instant::now();
    while start.elapsed() < SETTLE_TIMEOUT {
        send().await;
        if let Some(received) = inbound.recv_timeout(Duration::from_millis(100)).await {
            return received;
        }
    }
    panic!("nothing received within {SETTLE_TIMEOUT:?}");
}

/// Drains whatever is queued now (after a short grace period for in-flight messages).
pub async fn drain<M>(inbound: &mut Inbound<M>, grace: Duration) -> Vec<M> {
    let mut out = Vec::new();
    while let Some(received) = inbound.recv_timeout(grace).await {
        out.push(received.message);
    }
    out
}
