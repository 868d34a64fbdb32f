//! Publishes made-up telemetry for robots r0..r{N-1} of a team, through navchain-net, so that
//! a client (tests/python/test_telemetry.py, or any Zenoh tool) can be tried without a node.
//!
//! ```sh
//! cargo run -p navchain-net --example telemetry_publisher -- \
//!     --listen tcp/127.0.0.1:7447 --team demo --robots 3 --seconds 60
//! ```
//!
//! Robot r0 listens on `--listen`; the others connect to it, like robots joining a base.

use std::process::ExitCode;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use navchain_net::{
    LandmarkSeen, NetConfig, Position, TELEMETRY_SCHEMA_VERSION, Telemetry, Transport,
};

/// Most robots one publisher simulates (each is a Zenoh session).
const ROBOTS_MAX: usize = 32;

struct Args {
    listen: String,
    team: String,
    robots: usize,
    seconds: u64,
    interval_ms: u64,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        listen: "tcp/127.0.0.1:7447".to_string(),
        team: "demo".to_string(),
        robots: 1,
        seconds: 30,
        interval_ms: 200,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--listen" => args.listen = value()?,
            "--team" => args.team = value()?,
            "--robots" => args.robots = number(&flag, &value()?)?,
            "--seconds" => args.seconds = number(&flag, &value()?)?,
            "--interval-ms" => args.interval_ms = number(&flag, &value()?)?,
            other => {
                return Err(format!(
                    "unknown argument {other}; use --listen EP --team T --robots N --seconds S --interval-ms MS"
                ));
            }
        }
    }
    if args.robots == 0 || args.robots > ROBOTS_MAX {
        return Err(format!(
            "--robots {}: must be in 1..={ROBOTS_MAX}",
            args.robots
        ));
    }
    if args.interval_ms == 0 {
        return Err("--interval-ms must be at least 1".to_string());
    }
    Ok(args)
}

fn number<T: std::str::FromStr>(flag: &str, text: &str) -> Result<T, String> {
    text.parse()
        .map_err(|_| format!("{flag} {text:?}: not a non-negative integer"))
}

fn now_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_millis() as u64)
        .unwrap_or(0)
}

/// A robot driving in a circle, seeing landmark `i` and the next one.
fn telemetry(team: &str, index: usize, tick: u64) -> Telemetry {
    let angle = tick as f64 * 0.05 + index as f64;
    Telemetry {
        schema: TELEMETRY_SCHEMA_VERSION,
        team: team.to_string(),
        robot: format!("r{index}"),
        public_key: format!("{:02x}", index).repeat(32),
        position: Some(Position {
            x_m: 100.0 + 20.0 * angle.cos(),
            y_m: 100.0 + 20.0 * angle.sin(),
        }),
        landmarks: vec![
            LandmarkSeen {
                id: index as u64,
                quality: 0.9,
            },
            LandmarkSeen {
                id: index as u64 + 1,
                quality: 0.4,
            },
        ],
        finalized_height: tick,
        stake: 100.0,
        navigability: 0.1 * index as f64,
        timestamp_ms: now_ms(),
        assist: Default::default(),
    }
}

async fn run(args: Args) -> Result<(), String> {
    let mut transports = Vec::with_capacity(args.robots);
    for index in 0..args.robots {
        let robot = format!("r{index}");
        let config = if index == 0 {
            NetConfig::new(&args.team, &robot).listen([args.listen.clone()])
        } else {
            NetConfig::new(&args.team, &robot).connect([args.listen.clone()])
        };
        let transport = Transport::open(config).await.map_err(|e| e.to_string())?;
        transport.declare_alive().await.map_err(|e| e.to_string())?;
        transports.push(transport);
    }
    println!(
        "publishing telemetry of {} robot(s) of team {} on {} for {} s",
        args.robots, args.team, args.listen, args.seconds
    );
    let start = Instant::now();
    let mut tick = 0u64;
    while start.elapsed() < Duration::from_secs(args.seconds) {
        for (index, transport) in transports.iter().enumerate() {
            let sample = telemetry(&args.team, index, tick);
            transport
                .publish_telemetry(&sample)
                .await
                .map_err(|e| e.to_string())?;
        }
        tick += 1;
        tokio::time::sleep(Duration::from_millis(args.interval_ms)).await;
    }
    for transport in transports {
        transport.close().await.map_err(|e| e.to_string())?;
    }
    Ok(())
}

#[tokio::main]
async fn main() -> ExitCode {
    let result = match parse_args() {
        Ok(args) => run(args).await,
        Err(message) => {
            eprintln!("telemetry_publisher: {message}");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("telemetry_publisher: {message}");
            ExitCode::FAILURE
        }
    }
}
