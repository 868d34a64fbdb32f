//! The attacks on the outcome rules, as a [`LoopHook`]: the Byzantine behaviours `slanderer`,
//! `farmer` and `sybil` of a scenario (docs/SIMULATION.md, "Byzantine robots").
//!
//! Each loop, after recognition:
//! - a **slanderer** (and a **sybil**, a new identity with no stake) signs `reports_per_loop`
//!   failed `NavOutcome`s that name a real claim of its target: the first landmark of the
//!   target's latest finalized observation, on a one-hop route through the target;
//! - a **farmer** signs `reports_per_loop` successful `NavOutcome`s along its partner, homing
//!   on a landmark of the partner's latest finalized observation, so that the ledger would pay
//!   the partner if rewards were minted.
//!
//! The outcomes are made up: nobody navigated. They are valid transactions, so they become
//! final, and the ledger's outcome rules decide what they move (docs/PROTOCOL.md, "Outcome
//! rules").

use navchain_core::{LandmarkId, RobotId};
use navchain_ledger::tx::{ContradictedClaim, NavOutcome, NavResult};

use crate::error::SimError;
use crate::hooks::{LoopContext, LoopHook};
use crate::scenario::{Behaviour, ByzantineConfig, Scenario};

/// One attacker and what it does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Attacker {
    pub robot: u32,
    pub behaviour: Behaviour,
    /// The slandered robot, or the farming partner.
    pub other: u32,
    pub reports_per_loop: u32,
}

/// The attack hook. See the module docs.
#[derive(Clone, Debug, Default)]
pub struct AttackHook {
    pub attackers: Vec<Attacker>,
    /// Made-up outcomes submitted, per behaviour.
    pub slanders_sent: u64,
    pub farms_sent: u64,
    /// Every accusation the finalized state held at some tick of the run, by `(claimant,
    /// reporter, height)`: the stake each counted report took (micro-units).
    pub accusations: std::collections::BTreeMap<(u32, u32, u64), u64>,
}

fn default_target(robot: u32) -> u32 {
    if robot == 0 { 1 } else { 0 }
}

impl AttackHook {
    /// The attackers of a scenario (`None` when it has none). Farmers without a `partner` pair
    /// up in listing order; an odd one out farms with the first farmer.
    pub fn from_scenario(scenario: &Scenario) -> Option<AttackHook> {
        let farmers: Vec<&ByzantineConfig> = scenario
            .byzantine
            .iter()
            .filter(|b| b.behaviour == Behaviour::Farmer)
            .collect();
        let mut attackers = Vec::new();
        for b in &scenario.byzantine {
            let other = match b.behaviour {
                Behaviour::Slanderer | Behaviour::Sybil => {
                    b.target.unwrap_or_else(|| default_target(b.robot))
                }
                Behaviour::Farmer => match b.partner {
                    Some(p) => p,
                    None => {
                        let at = farmers.iter().position(|f| f.robot == b.robot).unwrap_or(0);
                        let mate = if at % 2 == 0 { at + 1 } else { at - 1 };
                        match farmers.get(mate) {
                            Some(f) => f.robot,
                            None => farmers
                                .first()
                                .map(|f| f.robot)
                                .filter(|&f| f != b.robot)
                                .unwrap_or_else(|| default_target(b.robot)),
                        }
                    }
                },
                _ => continue,
            };
            attackers.push(Attacker {
                robot: b.robot,
                behaviour: b.behaviour,
                other,
                reports_per_loop: b.reports_per_loop,
            });
        }
        (!attackers.is_empty()).then(|| AttackHook {
            attackers,
            ..AttackHook::default()
        })
    }
}

impl LoopHook for AttackHook {
    fn name(&self) -> &str {
        "attacks"
    }

    fn on_loop(&mut self, ctx: &mut LoopContext<'_>) -> Result<(), SimError> {
        for a in self.attackers.clone() {
            let Some(landmark) = ctx
                .state()
                .observation(RobotId(a.other))
                .and_then(|o| o.recognitions.first())
                .map(|r| r.landmark)
            else {
                continue;
            };
            for _ in 0..a.reports_per_loop {
                let result = if a.behaviour == Behaviour::Farmer {
                    NavResult::Reached
                } else {
                    NavResult::Failed {
                        hop: 0,
                        contradicted: Some(ContradictedClaim {
                            claimant: RobotId(a.other),
                            landmark,
                        }),
                    }
                };
                ctx.submit_nav_outcome(NavOutcome {
                    robot: RobotId(a.robot),
                    goal: LandmarkId(landmark.0),
                    chain: vec![RobotId(a.other)],
                    landmarks: vec![landmark],
                    result,
                    tick: ctx.tick,
                    recovered: Vec::new(),
                })?;
                if a.behaviour == Behaviour::Farmer {
                    self.farms_sent += 1;
                } else {
                    self.slanders_sent += 1;
                }
            }
        }
        Ok(())
    }

    fn on_tick(&mut self, ctx: &mut LoopContext<'_>) -> Result<(), SimError> {
        for a in ctx.state().accusations() {
            self.accusations
                .entry((a.claimant.0, a.reporter.0, a.height))
                .or_insert(a.amount.0);
        }
        Ok(())
    }

    fn report(&self) -> Option<serde_json::Value> {
        Some(serde_json::json!({
            "accusations_counted": self.accusations.len(),
            "accusations": self
                .accusations
                .iter()
                .map(|(&(claimant, reporter, height), &amount)| {
                    serde_json::json!([claimant, reporter, height, amount])
                })
                .collect::<Vec<_>>(),
            "attackers": self.attackers.len(),
            "slanders_sent": self.slanders_sent,
            "farms_sent": self.farms_sent,
        }))
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    // The behaviours parse from a scenario file, farmers pair up, and a short run on the real
    // ledger: the slanderer's reports are final but count once against its target in the
    // window, the zero-stake sybil's count never, and the farming pair's stake is unchanged by
    // its own made-up outcomes (nothing minted).
    #[test]
    fn slanderer_farmer_sybil_on_the_ledger() {
        let (base, _) = crate::scenario::load("paper").unwrap();
        let mut text = String::from(include_str!("../../../scenarios/paper.toml"));
        text.push_str(
            r#"
[[byzantine]]
robot = 1
behaviour = "slanderer"
target = 0
reports_per_loop = 10

[[byzantine]]
robot = 2
behaviour = "sybil"
target = 0

[[byzantine]]
robot = 3
behaviour = "farmer"

[[byzantine]]
robot = 4
behaviour = "farmer"
"#,
        );
        let mut scenario = crate::scenario::parse(&text, "test").unwrap();
        assert_eq!(scenario.robot_count(), base.robot_count());
        scenario.loops = 6;
        scenario.events.clear();
        scenario.navigation.tasks_per_loop = 0;
        scenario.output.plots = false;
        scenario.output.mcap = false;
        let hook = AttackHook::from_scenario(&scenario).unwrap();
        let others: Vec<(u32, u32)> = hook.attackers.iter().map(|a| (a.robot, a.other)).collect();
        assert_eq!(others, vec![(1, 0), (2, 0), (3, 4), (4, 3)]);
        let source = crate::scenario::ScenarioSource {
            label: "test".into(),
            base_dir: None,
        };
        let result = crate::run::run(&scenario, &source, 5, &mut [], &mut |_| {}).unwrap();
        let report = result.hook_reports.get("attacks").unwrap();
        assert!(report["slanders_sent"].as_u64().unwrap() >= 20);
        assert!(report["farms_sent"].as_u64().unwrap() >= 20);
        let accusations = report["accusations"].as_array().unwrap();
        let by = |reporter: u64| {
            accusations
                .iter()
                .filter(|a| a[1].as_u64() == Some(reporter))
                .count()
        };
        assert_eq!(by(1), 1, "{accusations:?}");
        assert_eq!(by(2), 0, "a sybil has no stake to report with");
        let genesis = result.team.stakes();
        assert_eq!(genesis[2], 0);
        let last = result.blocks.last().unwrap();
        let pair = last.stakes[3] + last.stakes[4];
        assert!(
            (pair - (genesis[3] + genesis[4]) as f64).abs() < 1e-9,
            "the pair holds {pair}"
        );
    }
}
