//! Run a scenario without the CLI and print the comparison table:
//! `cargo run -p navchain-sim --example run_scenario -- paper 1 /tmp/out`.

fn main() -> Result<(), navchain_sim::SimError> {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("paper", String::as_str);
    let (scenario, source) = navchain_sim::scenario::load(name)?;
    let seed = args
        .get(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(scenario.seed);
    let out = std::path::PathBuf::from(args.get(3).map_or("navchain-out", String::as_str));
    let result = navchain_sim::run::run(&scenario, &source, seed, &mut [], &mut |_| {})?;
    let report = navchain_sim::report::Report::from_run(&result);
    navchain_sim::output::write_all(&result, &report, &out)?;
    print!("{}", report.comparison_table());
    Ok(())
}
