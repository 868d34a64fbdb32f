//! The state harness with membership: a join whose new robot then ranks into the committee (so
//! the harness's certificates need its vote, and its own transactions its signature), a leave
//! and an unbond too early, all through every check of `state::run`.

use navchain_core::{RobotId, Stake};
use navchain_fuzz::state::{BodySpec, NonceSpec, Signing, Step, TxSpec, run_steps};

fn tx(body: BodySpec) -> Step {
    Step::Tx(TxSpec {
        nonce: NonceSpec::Next,
        signing: Signing::Valid,
        body,
    })
}

fn block() -> Step {
    Step::Block {
        proposer: 0,
        round: 0,
        timestamp_step: 5,
    }
}

#[test]
fn a_joined_robot_votes_signs_and_the_rules_hold() {
    let member = |robot: u8, op: u8, bond: u32| {
        tx(BodySpec::Member {
            robot,
            op,
            key_seed: 7,
            bond,
        })
    };
    let steps = vec![
        // Robot 0 (40) sponsors a new robot with 35: it becomes the largest member.
        member(0, 0, 35_000),
        block(),
        // The new robot 4 observes, signed with its own key; robot 1 leaves; robot 2's unbond
        // comes before any leave of its own and is refused.
        tx(BodySpec::Observe {
            robot: 4,
            tick: 3,
            recognitions: vec![(1, 9000)],
            sorted: true,
        }),
        member(1, 1, 0),
        member(2, 2, 0),
        block(),
        block(),
    ];
    let state = run_steps(&steps);
    assert_eq!(state.robot_count(), 5);
    assert_eq!(state.stake_of(RobotId(4)), Stake::from_units(35));
    assert_eq!(state.stake_of(RobotId(0)), Stake::from_units(5));
    assert!(
        state.observation(RobotId(4)).is_some(),
        "the joined robot's own Observe applied"
    );
    assert_eq!(state.stake_of(RobotId(1)), Stake::ZERO);
    assert_eq!(state.unbonding_of(RobotId(1)).0, Stake::from_units(30));
    assert!(
        state.committee().members.iter().any(|m| m.id == RobotId(4)),
        "the joined robot is in the committee"
    );
    assert_eq!(
        state.next_nonce(RobotId(2)),
        0,
        "the early unbond was refused"
    );
}
