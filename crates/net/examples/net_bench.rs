//! Loopback figures of the transport alone, the floor under the node's finality and throughput:
//! consensus round-trip latency (median, p99) and one-way transaction message rate, between two
//! sessions on 127.0.0.1. Prints a table; asserts nothing.
//!
//! ```sh
//! cargo run -p navchain-net --example net_bench -- [round_trips] [tx_messages] [tx_bytes]
//! ```
//! Defaults: 2000 round trips, 100000 tx messages of 256 bytes. It is an example rather than a
//! `benches/` target so that it reuses the dev-profile build of zenoh (opt-level 3 for
//! dependencies) instead of a second, release build of the whole tree.

use std::net::TcpListener;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use navchain_net::{NetConfig, Reject, Transport};

/// Longest a single round trip or the whole tx run may take before the run is declared failed.
const STEP_TIMEOUT: Duration = Duration::from_secs(30);

fn free_port() -> Result<u16, String> {
    let listener = TcpListener::bind("127.0.0.1:0").map_err(|e| e.to_string())?;
    Ok(listener.local_addr().map_err(|e| e.to_string())?.port())
}

fn config(robot: &str, port: u16, connect: Option<u16>) -> NetConfig {
    let mut config = NetConfig::new("bench", robot)
        .listen([format!("tcp/127.0.0.1:{port}")])
        .connect(connect.map(|p| format!("tcp/127.0.0.1:{p}")));
    config.gossip_scouting = false;
    config
}

fn accept_all(bytes: &[u8]) -> Result<Vec<u8>, Reject> {
    Ok(bytes.to_vec())
}

fn percentile(sorted: &[Duration], fraction: f64) -> Duration {
    let index = ((sorted.len() as f64 - 1.0) * fraction).round() as usize;
    sorted.get(index).copied().unwrap_or_default()
}

fn parse(arg: Option<String>, default: usize) -> Result<usize, String> {
    match arg {
        None => Ok(default),
        Some(text) => text
            .parse()
            .map_err(|_| format!("{text:?} is not a positive integer")),
    }
}

async fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let round_trips = parse(args.next(), 2_000)?.max(1);
    let tx_messages = parse(args.next(), 100_000)?.max(1);
    let tx_bytes = parse(args.next(), 256)?.max(1);

    let port_a = free_port()?;
    let a = Transport::open(config("ra", port_a, None))
        .await
        .map_err(|e| e.to_string())?;
    let b = Transport::open(config("rb", free_port()?, Some(port_a)))
        .await
        .map_err(|e| e.to_string())?;
    let mut a_in = a
        .subscribe_consensus(accept_all)
        .await
        .map_err(|e| e.to_string())?;
    let mut b_in = b
        .subscribe_consensus(accept_all)
        .await
        .map_err(|e| e.to_string())?;
    let mut a_tx = a
        .subscribe_tx(accept_all)
        .await
        .map_err(|e| e.to_string())?;

    // Settle: wait until both directions deliver.
    let settle_start = Instant::now();
    loop {
        b.publish_consensus(vec![0])
            .await
            .map_err(|e| e.to_string())?;
        a.publish_consensus(vec![0])
            .await
            .map_err(|e| e.to_string())?;
        let a_ok = a_in
            .recv_timeout(Duration::from_millis(100))
            .await
            .is_some();
        let b_ok = b_in
            .recv_timeout(Duration::from_millis(100))
            .await
            .is_some();
        if a_ok && b_ok {
            break;
        }
        if settle_start.elapsed() > STEP_TIMEOUT {
            return Err("sessions did not connect".to_string());
        }
    }
    while a_in
        .recv_timeout(Duration::from_millis(200))
        .await
        .is_some()
    {}
    while b_in
        .recv_timeout(Duration::from_millis(200))
        .await
        .is_some()
    {}

    // Echo task: b sends back every consensus message it receives.
    let echo = tokio::spawn(async move {
        while let Some(message) = b_in.recv().await {
            if b.publish_consensus(message.message).await.is_err() {
                break;
            }
        }
        b
    });

    let payload = vec![7u8; 200];
    let mut rtts = Vec::with_capacity(round_trips);
    for _ in 0..round_trips {
        let start = Instant::now();
        a.publish_consensus(payload.clone())
            .await
            .map_err(|e| e.to_string())?;
        let echoed = a_in
            .recv_timeout(STEP_TIMEOUT)
            .await
            .ok_or("a round trip was lost")?;
        if echoed.message != payload {
            return Err("the echo is not the message sent".to_string());
        }
        rtts.push(start.elapsed());
    }
    rtts.sort();
    echo.abort();

    // One-way tx rate: a fresh sender, so the echo task does not compete.
    let c = Transport::open(config("rc", free_port()?, Some(port_a)))
        .await
        .map_err(|e| e.to_string())?;
    let settle_start = Instant::now();
    loop {
        c.publish_tx(vec![0]).await.map_err(|e| e.to_string())?;
        if a_tx
            .recv_timeout(Duration::from_millis(100))
            .await
            .is_some()
        {
            break;
        }
        if settle_start.elapsed() > STEP_TIMEOUT {
            return Err("tx sender did not connect".to_string());
        }
    }
    while a_tx
        .recv_timeout(Duration::from_millis(200))
        .await
        .is_some()
    {}
    let counting = tokio::spawn(async move {
        let mut count = 0usize;
        let mut last = Instant::now();
        while count < tx_messages {
            match a_tx.recv_timeout(Duration::from_secs(2)).await {
                Some(_) => {
                    count += 1;
                    last = Instant::now();
                }
                None => break,
            }
        }
        (count, last)
    });
    let tx_payload = vec![9u8; tx_bytes];
    let start = Instant::now();
    for _ in 0..tx_messages {
        c.publish_tx(tx_payload.clone())
            .await
            .map_err(|e| e.to_string())?;
    }
    let (received, last) = counting.await.map_err(|e| e.to_string())?;
    let tx_elapsed = last.duration_since(start);
    let stats = a.stats();

    println!("navchain-net loopback (2 sessions, tcp/127.0.0.1, dev profile, deps opt-level 3)");
    println!("| measure                         | value        |");
    println!("|---------------------------------|--------------|");
    println!("| consensus round trips           | {round_trips:>12} |");
    println!(
        "| round trip p50 (ms)             | {:>12.3} |",
        percentile(&rtts, 0.5).as_secs_f64() * 1e3
    );
    println!(
        "| round trip p99 (ms)             | {:>12.3} |",
        percentile(&rtts, 0.99).as_secs_f64() * 1e3
    );
    println!("| tx messages sent / received     | {tx_messages:>5} / {received:>5} |");
    println!("| tx message size (bytes)         | {tx_bytes:>12} |");
    println!(
        "| tx messages per second          | {:>12.0} |",
        received as f64 / tx_elapsed.as_secs_f64().max(1e-9)
    );
    println!(
        "| tx MB per second                | {:>12.1} |",
        (received * tx_bytes) as f64 / tx_elapsed.as_secs_f64().max(1e-9) / 1e6
    );
    println!(
        "| receiver dropped_queue_full     | {:>12} |",
        stats.dropped_queue_full
    );
    Ok(())
}

#[tokio::main]
async fn main() -> ExitCode {
    match run().await {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("net_bench: {message}");
            ExitCode::FAILURE
        }
    }
}
