//! `navchain keygen`, `genesis`, `node` (config errors) and `inspect` as a user runs them.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod node_support;

use std::os::unix::fs::PermissionsExt;
use std::process::{Command, Output};

use node_support::navchain;

fn run(args: &[&str]) -> Output {
    Command::new(navchain()).args(args).output().unwrap()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).to_string()
}

// keygen writes a 0600 key file and refuses to overwrite it; genesis takes key files and hex
// keys with stakes; a node config with an unknown key exits 2 naming the file, line and key.
#[test]
fn keygen_genesis_and_config_errors() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("r0.key");
    let key_str = key.to_str().unwrap();
    let output = run(&["keygen", "--out", key_str]);
    assert!(output.status.success(), "{}", stderr(&output));
    let public = String::from_utf8_lossy(&output.stdout).trim().to_string();
    assert_eq!(public.len(), 64);
    let mode = std::fs::metadata(&key).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o600);
    let again = run(&["keygen", "--out", key_str]);
    assert_eq!(
        again.status.code(),
        Some(2),
        "must not overwrite a key file"
    );

    let key1 = dir.path().join("r1.key");
    assert!(
        run(&["keygen", "--out", key1.to_str().unwrap()])
            .status
            .success()
    );
    let genesis = dir.path().join("genesis.json");
    let robot0 = format!("{key_str}=100");
    let robot1 = format!("{}=50", key1.to_str().unwrap());
    let output = run(&[
        "genesis",
        "--team",
        "alpha",
        "--robot",
        &robot0,
        "--robot",
        &robot1,
        "--landmarks",
        "10",
        "--out",
        genesis.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&genesis).unwrap()).unwrap();
    assert_eq!(json["team"], "alpha");
    assert_eq!(json["genesis"]["robots"][0]["key"], public.as_str());
    assert_eq!(json["genesis"]["robots"][1]["stake"], 50_000_000);

    let bad_robot = run(&[
        "genesis",
        "--team",
        "alpha",
        "--robot",
        "nope.key=1",
        "--out",
        "/tmp/never.json",
    ]);
    assert_eq!(bad_robot.status.code(), Some(2));
    assert!(
        stderr(&bad_robot).contains("nope.key"),
        "{}",
        stderr(&bad_robot)
    );

    let config = dir.path().join("node.toml");
    std::fs::write(
        &config,
        "key_file = \"r0.key\"\ngenesis_file = \"genesis.json\"\nstore_path = \"r0.redb\"\n\n[net]\nlisten = [\"tcp/127.0.0.1:1\"]\nspeed = 3\n",
    )
    .unwrap();
    let output = run(&["node", "--config", config.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    let message = stderr(&output);
    assert_eq!(message.lines().count(), 1, "{message}");
    assert!(
        message.contains("node.toml:7") && message.contains("speed"),
        "{message}"
    );
}

// inspect verifies a store written by a real node, and a store with one flipped byte makes
// both inspect and the node refuse it, naming the table and key.
#[test]
fn inspect_verifies_and_refuses_corrupt_stores() {
    use std::time::Duration;
    let dir = tempfile::tempdir().unwrap();
    let mut team = node_support::Team::setup(&dir.path().join("tn"), 4);
    for node in 0..4 {
        team.start(node);
    }
    team.wait_height(0, 5, Duration::from_secs(30));
    team.stop_all_cleanly();
    let store = team.store(0);
    let genesis = team.dir.join("genesis.json");
    let output = run(&[
        "inspect",
        "--store",
        store.to_str().unwrap(),
        "--genesis",
        genesis.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("height=1 hash="), "{stdout}");
    assert!(stdout.contains("checksums and links verified"), "{stdout}");
    assert!(stdout.contains("replayed"), "{stdout}");

    // Flip one byte inside the stored certificate of height 1 (its votes carry the block hash).
    let certificate_needle = {
        let s = navchain_store::Store::open(&store).unwrap();
        s.certificate(1).unwrap().unwrap()
    };
    // redb copies pages on write, so stale copies may exist too: flip the byte in every copy.
    let mut bytes = std::fs::read(&store).unwrap();
    let hits: Vec<usize> = bytes
        .windows(certificate_needle.len())
        .enumerate()
        .filter(|(_, w)| *w == certificate_needle.as_slice())
        .map(|(i, _)| i)
        .collect();
    assert!(!hits.is_empty(), "certificate 1 is in the file");
    for at in hits {
        bytes[at + certificate_needle.len() / 2] ^= 0xff;
    }
    std::fs::write(&store, &bytes).unwrap();
    let output = run(&["inspect", "--store", store.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(1));
    let message = stderr(&output);
    // redb 5 checks every page's checksum on open, so the flip is found there, before our own
    // record checksum would name the table and key.
    assert!(
        message.contains("table 'certificates' at key 1")
            || message.contains("table 'redb' at key file"),
        "{message}"
    );
    assert!(message.contains("r0.redb: corrupt record"), "{message}");
    team.start(0);
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    let log = team.log(0);
    loop {
        let text = std::fs::read_to_string(team.dir.join("r0.err")).unwrap_or_default();
        if text.contains("corrupt record") {
            break;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "node started on a corrupt store: {}",
            std::fs::read_to_string(&log).unwrap()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `navchain genesis` of team alpha with the one robot of `key` (stake 1), written to `out`.
fn genesis_of_one(key: &std::path::Path, out: &std::path::Path) -> Output {
    let robot = format!("{}=1", key.display());
    run(&[
        "genesis",
        "--team",
        "alpha",
        "--robot",
        &robot,
        "--out",
        out.to_str().unwrap(),
    ])
}

// A keygen that fails while writing (here the file size limit, as on a full disk) exits 1 and
// leaves no file behind, so the retry works; a key file other users may read is refused by
// every command that reads it, naming the fix (issue 15).
#[test]
fn failed_keygen_leaves_nothing_and_shared_keys_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("r0.key");
    // SIGXFSZ ignored (it stays ignored across exec), so the write fails with EFBIG instead.
    let output = Command::new("sh")
        .arg("-c")
        .arg("trap '' XFSZ; ulimit -f 0; exec \"$0\" keygen --out \"$1\"")
        .arg(navchain())
        .arg(&key)
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1), "{}", stderr(&output));
    assert_eq!(stderr(&output).lines().count(), 1, "{}", stderr(&output));
    assert!(!key.exists(), "a failed keygen left {}", key.display());
    let retry = run(&["keygen", "--out", key.to_str().unwrap()]);
    assert!(retry.status.success(), "{}", stderr(&retry));

    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o644)).unwrap();
    let genesis = dir.path().join("genesis.json");
    let output = genesis_of_one(&key, &genesis);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    let message = stderr(&output);
    assert!(
        message.contains("r0.key") && message.contains("0644") && message.contains("chmod 600"),
        "{message}"
    );
    assert!(!genesis.exists());
}

// A config naming a key, genesis or store that is not there exits 2 (bad input), naming the
// file; so does a listen port past 65535, before any network is opened (issue 15).
#[test]
fn missing_files_and_bad_ports_are_input_errors() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("r0.key");
    assert!(
        run(&["keygen", "--out", key.to_str().unwrap()])
            .status
            .success()
    );
    let made = genesis_of_one(&key, &dir.path().join("genesis.json"));
    assert!(made.status.success(), "{}", stderr(&made));
    let config = |key: &str, genesis: &str, store: &str, listen: &str| {
        let path = dir.path().join("node.toml");
        std::fs::write(
            &path,
            format!(
                "key_file = \"{key}\"\ngenesis_file = \"{genesis}\"\nstore_path = \"{store}\"\n\n[net]\nlisten = [\"{listen}\"]\nmulticast_scouting = false\n"
            ),
        )
        .unwrap();
        run(&["node", "--config", path.to_str().unwrap()])
    };
    let cases = [
        (
            config("nope.key", "genesis.json", "r0.redb", "tcp/127.0.0.1:0"),
            "nope.key",
        ),
        (
            config("r0.key", "nope.json", "r0.redb", "tcp/127.0.0.1:0"),
            "nope.json",
        ),
        (
            config("r0.key", "genesis.json", "gone/r0.redb", "tcp/127.0.0.1:0"),
            "store_path",
        ),
        (
            config("r0.key", "genesis.json", ".", "tcp/127.0.0.1:0"),
            "is a directory",
        ),
        (
            config("r0.key", "genesis.json", "r0.redb", "tcp/127.0.0.1:99999"),
            "tcp/127.0.0.1:99999",
        ),
    ];
    for (output, named) in cases {
        let message = stderr(&output);
        assert_eq!(output.status.code(), Some(2), "{message}");
        assert_eq!(message.lines().count(), 1, "{message}");
        assert!(message.contains(named), "{named}: {message}");
        assert!(!message.contains(".cargo"), "{message}");
    }
    assert!(!dir.path().join("r0.redb").exists());
}
