//! chain.jsonl written while the run goes (`ChainStream`) has the bytes of an export of the
//! finished chain; a stream dropped unfinished leaves no file; a stream is refused a chain
//! that is not the one it was handed.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_sim::chain_stream::ChainStream;
use navchain_sim::output;
use navchain_sim::report::Report;
use navchain_sim::run::{self, RunResult};
use navchain_sim::scenario;

fn paper() -> (scenario::Scenario, scenario::ScenarioSource) {
    let (mut scenario, source) = scenario::load("paper").expect("paper scenario");
    scenario.output.plots = false;
    scenario.output.mcap = false;
    (scenario, source)
}

/// A paper run whose ledger hands its blocks to `stream`.
fn streamed_run(stream: &ChainStream, seed: u64) -> RunResult {
    let (scenario, source) = paper();
    run::run_streaming_chain(&scenario, &source, seed, stream, &mut [], &mut |_| {}).expect("run")
}

#[test]
fn a_streamed_chain_is_the_exported_chain() {
    let streamed = tempfile::tempdir().expect("tempdir");
    let stream = ChainStream::create(streamed.path()).expect("stream");
    let result = streamed_run(&stream, 7);
    assert!(
        streamed.path().join("chain.jsonl.partial").exists(),
        "written to the partial file while the run goes"
    );
    drop(stream);
    output::write_all(&result, &Report::from_run(&result), streamed.path()).expect("write");
    assert!(!streamed.path().join("chain.jsonl.partial").exists());
    let timings: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(streamed.path().join("timings.json")).expect("timings.json"),
    )
    .expect("json");
    assert!(timings["chain_jsonl_during_run"].as_f64().is_some());

    // The same run exported after the fact.
    let after = tempfile::tempdir().expect("tempdir");
    let (scenario, source) = paper();
    let plain = run::run(&scenario, &source, 7, &mut [], &mut |_| {}).expect("run");
    output::write_all(&plain, &Report::from_run(&plain), after.path()).expect("write");
    let a = std::fs::read(streamed.path().join("chain.jsonl")).expect("chain.jsonl");
    let b = std::fs::read(after.path().join("chain.jsonl")).expect("chain.jsonl");
    assert!(a.len() > 1000 && a.iter().filter(|&&c| c == b'\n').count() > 3);
    assert_eq!(a, b, "the same bytes");
}

#[test]
fn an_unfinished_stream_leaves_no_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let stream = ChainStream::create(dir.path()).expect("stream");
    let result = streamed_run(&stream, 3);
    assert!(!result.ledger.chain.is_empty());
    drop(stream);
    drop(result);
    assert!(!dir.path().join("chain.jsonl.partial").exists());
    assert!(!dir.path().join("chain.jsonl").exists());
}

#[test]
fn a_stream_refuses_another_chain() {
    let dir = tempfile::tempdir().expect("tempdir");
    let stream = ChainStream::create(dir.path()).expect("stream");
    let result = streamed_run(&stream, 3);
    let other = tempfile::tempdir().expect("tempdir");
    let other_stream = ChainStream::create(other.path()).expect("stream");
    let other_run = streamed_run(&other_stream, 4);
    let error = stream
        .finish(&result.ledger.genesis, &other_run.ledger.chain)
        .expect_err("another seed's chain");
    assert!(error.to_string().contains("are not its chain's"), "{error}");
    // Its own chain still finishes.
    stream
        .finish(&result.ledger.genesis, &result.ledger.chain)
        .expect("its own chain");
    assert!(dir.path().join("chain.jsonl").exists());
}

#[test]
fn a_chain_that_does_not_apply_fails_and_leaves_no_file() {
    let (scenario, source) = paper();
    let one = run::run(&scenario, &source, 3, &mut [], &mut |_| {}).expect("run");
    let other = run::run(&scenario, &source, 4, &mut [], &mut |_| {}).expect("run");
    let dir = tempfile::tempdir().expect("tempdir");
    let stream = ChainStream::create(dir.path()).expect("stream");
    // Seed 4's blocks on seed 3's genesis: the writer's replay refuses the first one.
    let error = stream
        .finish(&one.ledger.genesis, &other.ledger.chain)
        .expect_err("blocks of another genesis");
    assert!(error.to_string().contains("export block"), "{error}");
    assert!(!dir.path().join("chain.jsonl.partial").exists());
    assert!(!dir.path().join("chain.jsonl").exists());
    let again = stream
        .finish(&one.ledger.genesis, &one.ledger.chain)
        .expect_err("finished once already");
    assert!(again.to_string().contains("finished already"), "{again}");
}
