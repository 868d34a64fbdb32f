//! Scripted events: what changes in which loops.
//!
//! - `pair_quality`: the match quality of the landmarks two robots have in common is capped
//!   (both robots' recognitions of those landmarks). This is the paper's valley in
//!   navigability: the pair's consensus score falls, and rises again when the event ends.
//! - `quality`: every recognition of some robots (or all) is capped: fog, night.
//! - `offline`: some robots submit nothing in those loops.

use crate::recognition::{Drawn, common_by};
use crate::scenario::{EventConfig, EventKind, Scenario};

/// The scenario's events, queried per loop.
#[derive(Clone, Debug, Default)]
pub struct Events {
    events: Vec<EventConfig>,
}

impl Events {
    pub fn new(scenario: &Scenario) -> Events {
        Events {
            events: scenario.events.clone(),
        }
    }

    fn active(&self, loop_index: u32) -> impl Iterator<Item = &EventConfig> {
        self.events
            .iter()
            .filter(move |e| (e.from_loop..=e.to_loop).contains(&loop_index))
    }

    /// Apply the quality caps active in this loop to the real recognitions.
    pub fn cap_qualities(&self, loop_index: u32, rows: &mut [Vec<Drawn>]) {
        for event in self.active(loop_index) {
            match event.kind {
                EventKind::PairQuality => {
                    let (Some(&a), Some(&b)) = (event.robots.first(), event.robots.get(1)) else {
                        continue;
                    };
                    let (Some(row_a), Some(row_b)) = (rows.get(a as usize), rows.get(b as usize))
                    else {
                        continue;
                    };
                    let shared = common_by(row_a, row_b, |d| d.0);
                    for robot in [a, b] {
                        if let Some(row) = rows.get_mut(robot as usize) {
                            for (landmark, quality) in row.iter_mut() {
                                if shared.binary_search(landmark).is_ok() {
                                    *quality = quality.min(event.quality);
                                }
                            }
                        }
                    }
                }
                EventKind::Quality => {
                    for (robot, row) in rows.iter_mut().enumerate() {
                        if event.robots.is_empty() || event.robots.contains(&(robot as u32)) {
                            for (_, quality) in row.iter_mut() {
                                *quality = quality.min(event.quality);
                            }
                        }
                    }
                }
                EventKind::Offline => {}
            }
        }
    }

    /// True when the robot submits nothing in this loop.
    pub fn offline(&self, loop_index: u32, robot: u32) -> bool {
        self.active(loop_index)
            .any(|e| e.kind == EventKind::Offline && e.robots.contains(&robot))
    }

    /// One line per event, for the report.
    pub fn describe(&self) -> Vec<String> {
        self.events
            .iter()
            .map(|e| {
                let what = match e.kind {
                    EventKind::PairQuality => format!(
                        "quality between robots {:?} capped at {}",
                        e.robots, e.quality
                    ),
                    EventKind::Quality if e.robots.is_empty() => {
                        format!("every quality capped at {}", e.quality)
                    }
                    EventKind::Quality => {
                        format!("quality of robots {:?} capped at {}", e.robots, e.quality)
                    }
                    EventKind::Offline => format!("robots {:?} offline", e.robots),
                };
                format!("loops {}..={}: {what}", e.from_loop, e.to_loop)
            })
            .collect()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::scenario;

    fn events(kind: EventKind, robots: Vec<u32>) -> Events {
        let (mut scenario, _) = scenario::load("paper").unwrap();
        scenario.events = vec![EventConfig {
            kind,
            robots,
            quality: 0.2,
            from_loop: 4,
            to_loop: 6,
        }];
        Events::new(&scenario)
    }

    // A pair event caps only the pair's common landmarks, only inside its loops.
    #[test]
    fn pair_quality_caps_common_only() {
        let events = events(EventKind::PairQuality, vec![0, 1]);
        let rows = vec![
            vec![(1, 0.9), (2, 0.9)],
            vec![(2, 0.8), (3, 0.8)],
            vec![(2, 0.7)],
        ];
        let mut during = rows.clone();
        events.cap_qualities(5, &mut during);
        assert_eq!(during[0], vec![(1, 0.9), (2, 0.2)]);
        assert_eq!(during[1], vec![(2, 0.2), (3, 0.8)]);
        assert_eq!(during[2], vec![(2, 0.7)]);
        let mut after = rows.clone();
        events.cap_qualities(7, &mut after);
        assert_eq!(after, rows);
    }

    // A quality event with no robots listed caps everyone; offline marks listed robots only.
    #[test]
    fn quality_and_offline() {
        let night = events(EventKind::Quality, vec![]);
        let mut rows = vec![vec![(1, 0.9)], vec![(2, 0.1)]];
        night.cap_qualities(4, &mut rows);
        assert_eq!(rows, vec![vec![(1, 0.2)], vec![(2, 0.1)]]);
        let off = events(EventKind::Offline, vec![3]);
        assert!(off.offline(6, 3));
        assert!(!off.offline(7, 3));
        assert!(!off.offline(5, 2));
    }
}
