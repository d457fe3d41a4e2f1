//! The estimate of a plan (`--dry-run`, the line before a run): time and output size.

use super::*;

/// What a run will cost, printed before it integrates (and by `--dry-run`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct Estimate {
    /// Grid points of the shard.
    pub points: usize,
    /// Result rows (lanes) of the shard.
    pub rows: usize,
    /// Chunks of the shard.
    pub chunks: usize,
    /// RK4 steps per lane.
    pub steps_per_lane: u64,
    /// Lane-steps of the shard.
    pub lane_steps: u64,
    /// Lanes and steps per lane of the calibration run.
    pub calibration: [u64; 2],
    /// Seconds the calibration run took.
    pub calibration_s: f64,
    /// Measured lane-steps per second.
    pub lane_steps_per_s: f64,
    /// Estimated seconds integrating.
    pub integrate_s: f64,
    /// Estimated bytes of results.csv (chunks/ holds as much again while the run lasts).
    pub results_bytes: u64,
}

impl std::fmt::Display for Estimate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "plan: {} point(s), {} row(s) in {} chunk(s), {} × {} steps = {:.3e} lane-steps; \
             estimated {} integrating at {:.2e} lane-steps/s (calibrated on {} lanes × {} steps in {:.1} ms); \
             results.csv ≈ {} (chunks/ as much again while it runs)",
            self.points,
            self.rows,
            self.chunks,
            self.rows,
            self.steps_per_lane,
            self.lane_steps as f64,
            human_s(self.integrate_s),
            self.lane_steps_per_s,
            self.calibration[0],
            self.calibration[1],
            self.calibration_s * 1e3,
            human_bytes(self.results_bytes)
        )
    }
}

pub(super) fn human_s(s: f64) -> String {
    if s < 0.01 {
        "< 0.01 s".into()
    } else if s < 90.0 {
        format!("{s:.2} s")
    } else if s < 5400.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

pub(super) fn human_bytes(b: u64) -> String {
    let b = b as f64;
    if b < 1e3 {
        format!("{b} B")
    } else if b < 1e6 {
        format!("{:.1} kB", b / 1e3)
    } else if b < 1e9 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.2} GB", b / 1e9)
    }
}

/// Estimates shard `(k, n)` of `plan` on `engine`: a short calibration run (at most 1 024 lanes
/// spread over the shard, at most four mesh cycles) gives the engine's throughput and the bytes
/// of a result row. It writes nothing and leaves no state behind.
pub fn estimate(plan: &Plan, engine: &mut dyn Engine, shard: (usize, usize)) -> Result<Estimate> {
    let range = plan.shard(shard.0, shard.1)?;
    let chunks = plan.chunks(range.clone()).len();
    let rows = range.len() * plan.rows_per_unit();
    let steps_per_lane = plan.schedule.total_steps();
    let lane_steps: u64 = range.clone().map(|u| plan.unit_work(u)).sum();
    let (points, first) = if range.is_empty() {
        (0, 0)
    } else {
        let a = plan.unit(range.start).first_point;
        let last = plan.unit(range.end - 1);
        let b = last.first_point + last.points;
        let (lo, hi) = (a.min(b), a.max(b));
        (hi - lo, lo)
    };
    let mut est = Estimate {
        points,
        rows,
        chunks,
        steps_per_lane,
        lane_steps,
        calibration: [0, 0],
        calibration_s: 0.0,
        lane_steps_per_s: 0.0,
        integrate_s: 0.0,
        results_bytes: 0,
    };
    let header = columns(plan);
    let header_bytes = csv_bytes(&header, &[])?.len() as u64;
    if points == 0 {
        est.results_bytes = header_bytes;
        return Ok(est);
    }
    let schedule = if plan.schedule.transient_mesh_cycles + plan.schedule.record_mesh_cycles > 4 {
        crate::model::Schedule {
            transient_mesh_cycles: 2,
            record_mesh_cycles: 2,
            ..plan.schedule
        }
    } else {
        plan.schedule
    };
    let lanes_n = points.min(plan.chunk_lanes.max(1)).min(1024);
    let picks: Vec<usize> = (0..lanes_n).map(|i| first + i * points / lanes_n).collect();
    let lanes: Vec<_> = picks.iter().map(|&p| plan.lane(p)).collect();
    let ctl = Control::default();
    // Warm-up (thread pool, GPU pipeline and buffers), then the timed run.
    let warm = Batch {
        schedule: crate::model::Schedule {
            transient_mesh_cycles: 0,
            record_mesh_cycles: 1,
            ..plan.schedule
        },
        tables: plan.tables.clone(),
        lanes: lanes[..1].to_vec(),
        systems: plan.systems(&picks[..1], &lanes[..1]),
        groups: plan.file.metrics,
    };
    engine.run(&warm, &ctl)?;
    let batch = Batch {
        schedule,
        tables: warm.tables,
        systems: plan.systems(&picks, &lanes),
        groups: plan.file.metrics,
        lanes,
    };
    let t = Instant::now();
    let (states, sys) = engine.run_systems(&batch, &ctl)?;
    let dt = t.elapsed().as_secs_f64().max(1e-6);
    let rate = batch.lane_steps() as f64 / dt;
    let direction =
        (plan.continuation == Continuation::Both).then_some(crate::sweep::plan::Direction::Up);
    let sample: Vec<Vec<String>> = picks
        .iter()
        .zip(batch.lanes.iter().zip(&states))
        .enumerate()
        .map(|(i, (&p, (l, s)))| output::row(plan, p, direction, l, s, sys.get(i)))
        .collect();
    let bytes = csv_bytes(&header, &sample)?.len() as u64 - header_bytes;
    est.calibration = [batch.lanes.len() as u64, schedule.total_steps()];
    est.calibration_s = dt;
    est.lane_steps_per_s = rate;
    est.integrate_s = lane_steps as f64 / rate;
    est.results_bytes = header_bytes + (bytes as f64 / sample.len() as f64 * rows as f64) as u64;
    Ok(est)
}
