//! The run's figures, each as SVG and PNG (see [`crate::plot`]):
//! - `trajectories`: every robot's path (the paper's Fig. 1);
//! - `team_first_last`: the team in the first and last loop, with lines from robots to the
//!   landmarks they have in common with another robot (Fig. 2);
//! - `navigability`: the mean of the navigability matrix at each block (Fig. 3);
//! - `proposers`: blocks proposed per robot;
//! - `stakes`: each robot's stake over blocks.

use std::path::{Path, PathBuf};

use navchain_core::Point;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::SimError;
use crate::plot::{FONT, Figure, LineChart, color, render};
use crate::run::{LoopRecord, RunResult};

/// Draw every figure into `dir`.
pub fn draw_all(run: &RunResult, dir: &Path) -> Result<Vec<PathBuf>, SimError> {
    let shown = (run.scenario.output.plot_robots_max as usize).min(run.team.len());
    let mut files = Vec::new();
    files.extend(render(
        &Trajectories { run, shown },
        &dir.join("trajectories"),
    )?);
    if let (Some(first), Some(last)) = (run.loops.first(), run.loops.last()) {
        files.extend(render(
            &TeamLoops {
                run,
                shown,
                loops: [first, last],
            },
            &dir.join("team_first_last"),
        )?);
    }
    files.extend(navigability_chart(run).render(&dir.join("navigability"))?);
    files.extend(render(&Proposers { run }, &dir.join("proposers"))?);
    files.extend(stakes_chart(run, shown).render(&dir.join("stakes"))?);
    Ok(files)
}

/// The maps of the world run this far past its width, so the legend (upper right) sits beside
/// the world and never over a robot, a path or a landmark.
const LEGEND_ROOM: f64 = 1.3;

fn type_name(run: &RunResult, robot: usize) -> String {
    run.team
        .robots
        .get(robot)
        .and_then(|r| run.team.types.get(r.kind))
        .map_or_else(String::new, |k| k.name.clone())
}

fn kind_of(run: &RunResult, robot: usize) -> usize {
    run.team.robots.get(robot).map_or(0, |r| r.kind)
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

struct Trajectories<'a> {
    run: &'a RunResult,
    shown: usize,
}

impl Figure for Trajectories<'_> {
    fn size(&self) -> (u32, u32) {
        (1250, 900)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let world = &self.run.world;
        let title = if self.shown < self.run.team.len() {
            format!(
                "Robot trajectories (first {} of {} robots; dot: start, ring: end)",
                self.shown,
                self.run.team.len()
            )
        } else {
            format!(
                "Robot trajectories over {} loops (dot: start, ring: end)",
                self.run.scenario.loops
            )
        };
        let mut chart = ChartBuilder::on(area)
            .caption(title, (FONT, 26))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..world.width * LEGEND_ROOM, 0.0..world.height)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("x")
            .y_desc("y")
            .label_style((FONT, 16))
            .axis_desc_style((FONT, 18))
            .draw()
            .map_err(err)?;
        let landmarks = landmarks_shown(&world.landmarks, self.run.loops.iter(), self.shown);
        let label = (landmarks.len() <= 2000).then(|| landmark_label(&landmarks, world));
        draw_walls(&mut chart, &world.walls)?;
        draw_landmarks(&mut chart, &landmarks, label)?;
        for (i, robot) in self.run.team.robots.iter().take(self.shown).enumerate() {
            let c = color(i);
            let points: Vec<(f64, f64)> = robot.trajectory.iter().map(|p| (p.x, p.y)).collect();
            chart
                .draw_series(LineSeries::new(points.iter().copied(), c.stroke_width(2)))
                .map_err(err)?
                .label(format!("P{i} {}", type_name(self.run, i)))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3))
                });
            if let (Some(start), Some(end)) = (points.first(), points.last()) {
                chart
                    .draw_series([
                        Circle::new(*start, 4, c.filled()),
                        Circle::new(*end, 6, c.stroke_width(2)),
                    ])
                    .map_err(err)?;
            }
        }
        if self.shown <= 20 {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font((FONT, 14))
                .draw()
                .map_err(err)?;
        }
        Ok(())
    }
}

/// Most landmarks a map draws: past this (the `large` world has 100,000), a map draws only the
/// landmarks the robots it shows claimed in `loops`, so it stays readable and small.
const LANDMARKS_DRAWN_MAX: usize = 5_000;

/// The landmarks a map draws: all of them in a small world, else those claimed by the first
/// `shown` robots in `loops`.
fn landmarks_shown<'a>(
    landmarks: &[Point],
    loops: impl Iterator<Item = &'a LoopRecord>,
    shown: usize,
) -> Vec<Point> {
    if landmarks.len() <= LANDMARKS_DRAWN_MAX {
        return landmarks.to_vec();
    }
    let mut seen = std::collections::BTreeSet::new();
    for record in loops {
        for row in record.claimed.iter().take(shown) {
            seen.extend(row.iter().map(|r| r.landmark.index()));
        }
    }
    seen.iter()
        .take(LANDMARKS_DRAWN_MAX)
        .filter_map(|&id| landmarks.get(id).copied())
        .collect()
}

/// Walls (they block line of sight) as thick dark segments, with a legend entry when any.
fn draw_walls<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    walls: &[navchain_core::Wall],
) -> Result<(), String> {
    if walls.is_empty() {
        return Ok(());
    }
    let ink = RGBColor(40, 40, 40);
    chart
        .draw_series(
            walls.iter().map(|w| {
                PathElement::new(vec![(w.a.x, w.a.y), (w.b.x, w.b.y)], ink.stroke_width(4))
            }),
        )
        .map_err(err)?
        .label("wall")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], ink.stroke_width(4)));
    Ok(())
}

/// The legend of the landmarks, saying when a map draws only some of them.
fn landmark_label(drawn: &[Point], world: &crate::world::SimWorld) -> &'static str {
    if drawn.len() < world.landmarks.len() {
        "landmark seen by the robots shown"
    } else {
        "landmark"
    }
}

fn draw_landmarks<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    landmarks: &[Point],
    label: Option<&'static str>,
) -> Result<(), String> {
    let red = RGBColor(220, 30, 30);
    let series = chart
        .draw_series(
            landmarks
                .iter()
                .map(|p| Circle::new((p.x, p.y), 4, red.filled())),
        )
        .map_err(err)?;
    if let Some(label) = label {
        series
            .label(label)
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, red.filled()));
    }
    Ok(())
}

struct TeamLoops<'a> {
    run: &'a RunResult,
    shown: usize,
    loops: [&'a LoopRecord; 2],
}

impl Figure for TeamLoops<'_> {
    fn size(&self) -> (u32, u32) {
        (2000, 820)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let panels = area.split_evenly((1, 2));
        for (panel, record) in panels.iter().zip(self.loops) {
            self.panel(panel, record)?;
        }
        Ok(())
    }
}

impl TeamLoops<'_> {
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        record: &LoopRecord,
    ) -> Result<(), String> {
        let world = &self.run.world;
        let which = if record.loop_index == 0 {
            "first"
        } else {
            "last"
        };
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("Team in the {which} loop (loop {})", record.loop_index),
                (FONT, 24),
            )
            .margin(14)
            .x_label_area_size(45)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..world.width * LEGEND_ROOM, 0.0..world.height)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("x")
            .y_desc("y")
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .draw()
            .map_err(err)?;
        let link = RGBColor(90, 90, 90);
        let mut lines = Vec::new();
        for pair in &record.pairs {
            if pair.a as usize >= self.shown || pair.b as usize >= self.shown {
                continue;
            }
            for &landmark in &pair.landmarks {
                let Some(l) = world.landmarks.get(landmark as usize) else {
                    continue;
                };
                for robot in [pair.a, pair.b] {
                    if let Some(p) = record.positions.get(robot as usize) {
                        lines.push(PathElement::new(
                            vec![(p.x, p.y), (l.x, l.y)],
                            link.mix(0.6).stroke_width(1),
                        ));
                    }
                }
            }
        }
        chart
            .draw_series(lines)
            .map_err(err)?
            .label("robot - common landmark")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], link.stroke_width(2))
            });
        let landmarks = landmarks_shown(&world.landmarks, std::iter::once(record), self.shown);
        draw_walls(&mut chart, &world.walls)?;
        draw_landmarks(
            &mut chart,
            &landmarks,
            Some(landmark_label(&landmarks, world)),
        )?;
        let mut drawn_kinds = Vec::new();
        for robot in 0..self.shown.min(record.positions.len()) {
            let kind = kind_of(self.run, robot);
            let c = color(kind);
            let p = record.positions[robot];
            let size = 7.0 * world.width / 1000.0;
            let square = Rectangle::new(
                [(p.x - size, p.y - size), (p.x + size, p.y + size)],
                c.filled(),
            );
            let series = chart.draw_series([square]).map_err(err)?;
            if !drawn_kinds.contains(&kind) {
                drawn_kinds.push(kind);
                series
                    .label(format!("robot: {}", type_name(self.run, robot)))
                    .legend(move |(x, y)| {
                        Rectangle::new([(x + 4, y - 5), (x + 14, y + 5)], c.filled())
                    });
            }
            if self.shown <= 30 {
                chart
                    .draw_series([Text::new(
                        format!("P{robot}"),
                        (p.x + size, p.y + size),
                        (FONT, 15),
                    )])
                    .map_err(err)?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .draw()
            .map_err(err)?;
        Ok(())
    }
}

fn navigability_chart(run: &RunResult) -> LineChart {
    let points: Vec<(f64, f64)> = run
        .blocks
        .iter()
        .map(|b| (b.height as f64, b.navigability_mean))
        .collect();
    let chart = LineChart::new(
        "Mean navigability over blocks",
        "block height",
        "mean of N_ij = alpha_ij C(r_i, r_j)",
    )
    .line("mean navigability at block", points, true);
    if run.baseline_navigability.is_empty() {
        return chart;
    }
    let baseline = run
        .baseline_navigability
        .iter()
        .map(|&(height, mean)| (height as f64, mean))
        .collect();
    chart.line("same seed without the scripted events", baseline, false)
}

fn stakes_chart(run: &RunResult, shown: usize) -> LineChart {
    // Stakes move only on `NavOutcome` and `Evidence` (DESIGN.md section 2): say so when a run
    // had neither, so flat lines read as the rule and not as a missing plot.
    let moved = run.blocks.last().is_some_and(|b| {
        b.stakes
            .iter()
            .zip(run.team.stakes())
            .any(|(s, s0)| *s != s0 as f64)
    });
    let title = if moved {
        "Stake over blocks".to_string()
    } else {
        "Stake over blocks (unchanged: no NavOutcome or Evidence in this run)".to_string()
    };
    let mut chart = LineChart::new(&title, "block height", "stake (units)");
    for robot in 0..shown {
        let points: Vec<(f64, f64)> = std::iter::once((
            0.0,
            run.team.stakes().get(robot).copied().unwrap_or(0) as f64,
        ))
        .chain(
            run.blocks
                .iter()
                .map(|b| (b.height as f64, b.stakes.get(robot).copied().unwrap_or(0.0))),
        )
        .collect();
        let label = if shown <= 12 {
            format!("P{robot} {}", type_name(run, robot))
        } else {
            String::new()
        };
        chart = chart.line(&label, points, false);
    }
    chart
}

struct Proposers<'a> {
    run: &'a RunResult,
}

impl Figure for Proposers<'_> {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let n = self.run.team.len();
        let mut counts = vec![0u64; n];
        for block in &self.run.blocks {
            if let Some(c) = counts.get_mut(block.proposer as usize) {
                *c += 1;
            }
        }
        // For a large team, show the robots that proposed at least once.
        let shown: Vec<(usize, u64)> = if n <= 40 {
            counts.iter().copied().enumerate().collect()
        } else {
            counts
                .iter()
                .copied()
                .enumerate()
                .filter(|(_, c)| *c > 0)
                .take(60)
                .collect()
        };
        let top = shown.iter().map(|(_, c)| *c).max().unwrap_or(1).max(1) as f64;
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!(
                    "Blocks proposed per robot ({} blocks)",
                    self.run.blocks.len()
                ),
                (FONT, 26),
            )
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..(shown.len() as f64 - 0.5), 0.0..top * 1.15)
            .map_err(err)?;
        let labels: Vec<String> = shown.iter().map(|(r, _)| format!("P{r}")).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc("robot")
            .y_desc("blocks proposed")
            .x_labels(shown.len().min(40))
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 {
                    labels.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 18))
            .draw()
            .map_err(err)?;
        for (slot, &(robot, count)) in shown.iter().enumerate() {
            let kind = kind_of(self.run, robot);
            let c = color(kind);
            let x = slot as f64;
            chart
                .draw_series([Rectangle::new(
                    [(x - 0.35, 0.0), (x + 0.35, count as f64)],
                    c.filled(),
                )])
                .map_err(err)?;
            chart
                .draw_series([Text::new(
                    count.to_string(),
                    (x - 0.1, count as f64 + top * 0.03),
                    (FONT, 15),
                )])
                .map_err(err)?;
        }
        for (kind, config) in self.run.team.types.iter().enumerate() {
            let c = color(kind);
            chart
                .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())
                .map_err(err)?
                .label(config.name.clone())
                .legend(move |(x, y)| {
                    Rectangle::new([(x + 4, y - 5), (x + 14, y + 5)], c.filled())
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 15))
            .draw()
            .map_err(err)?;
        Ok(())
    }
}
