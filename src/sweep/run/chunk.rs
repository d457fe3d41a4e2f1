//! One chunk of units through an engine (with continuation: one batch per speed step).

use super::*;

/// Lanes of a batch, their final states and (with systems) their final system states.
pub(super) type LanesAndStates = (
    Vec<LaneParams<f64>>,
    Vec<LaneState<f64>>,
    Vec<SystemState<f64>>,
);

/// Integrates the units of one chunk; returns its result rows in unit order (each unit's rows
/// in ascending point id).
pub fn run_chunk(
    plan: &Plan,
    units: Range<usize>,
    engine: &mut dyn Engine,
    tables: &mut Vec<NodeTable>,
    ctl: &Control,
) -> Result<Vec<Vec<String>>> {
    run_chunk_full(plan, units, engine, tables, ctl).map(|(rows, _)| rows)
}

/// A chunk's results rows and its Poincaré rows.
pub type ChunkRows = (Vec<Vec<String>>, Vec<Vec<String>>);

/// [`run_chunk`] with the chunk's Poincaré rows ([`crate::sweep::poincare::rows`]) in the same order.
pub fn run_chunk_full(
    plan: &Plan,
    units: Range<usize>,
    engine: &mut dyn Engine,
    tables: &mut Vec<NodeTable>,
    ctl: &Control,
) -> Result<ChunkRows> {
    let count = crate::sweep::poincare::count(plan)?;
    let mut run = |lanes: Vec<LaneParams<f64>>,
                   systems: Vec<SystemParams<f64>>,
                   tables: &mut Vec<NodeTable>|
     -> Result<LanesAndStates> {
        let batch = Batch {
            schedule: plan.schedule,
            tables: std::mem::take(tables),
            lanes,
            systems,
            groups: plan.file.metrics,
        };
        let out = engine.run_systems(&batch, ctl);
        *tables = batch.tables;
        let (states, sys) = out?;
        if states.len() != batch.lanes.len() || sys.len() != batch.systems.len() {
            return Err(Error::Other(format!(
                "engine returned {} states ({} system states) for {} lanes ({} systems)",
                states.len(),
                sys.len(),
                batch.lanes.len(),
                batch.systems.len()
            )));
        }
        Ok((batch.lanes, states, sys))
    };
    if plan.continuation == Continuation::None {
        let points: Vec<usize> = units.clone().map(|u| plan.unit(u).first_point).collect();
        let lanes: Vec<_> = points.iter().map(|&p| plan.lane(p)).collect();
        let systems = plan.systems(&points, &lanes);
        let (lanes, states, sys) = run(lanes, systems, tables)?;
        let mut rows = Vec::with_capacity(lanes.len());
        let mut samples = Vec::new();
        for (i, (&p, (l, s))) in points.iter().zip(lanes.iter().zip(&states)).enumerate() {
            rows.push(output::row(plan, p, None, l, s, sys.get(i)));
            samples.extend(crate::sweep::poincare::rows(plan, count, p, None, l, s));
        }
        return Ok((rows, samples));
    }
    let us: Vec<_> = units.map(|u| plan.unit(u)).collect();
    let marches: Vec<Vec<usize>> = us.iter().map(|u| u.march()).collect();
    let mut rows: Vec<Vec<Vec<String>>> = vec![Vec::with_capacity(plan.speeds); us.len()];
    let mut samples: Vec<Vec<Vec<Vec<String>>>> = vec![Vec::with_capacity(plan.speeds); us.len()];
    // Carried state per line: (x_d [µm], v [µm per mesh period], f_mesh [Hz], the system's
    // coordinates and rates).
    type Carry = (f64, f64, f64, Option<SystemState<f64>>);
    let mut carry: Vec<Option<Carry>> = vec![None; us.len()];
    for s in 0..plan.speeds {
        let mut lanes = Vec::with_capacity(us.len());
        let mut fm = Vec::with_capacity(us.len());
        let points: Vec<usize> = marches.iter().map(|m| m[s]).collect();
        for (i, &point) in points.iter().enumerate() {
            let mut lane = plan.lane(point);
            let (c, op) = plan.point(point);
            let f = op.mesh_frequency_hz(&c.pair);
            if let Some((q, v, f_prev, _)) = carry[i] {
                lane.dte0_um = q;
                lane.velocity0 = v * f_prev / f;
            }
            lanes.push(lane);
            fm.push(f);
        }
        let mut systems = plan.systems(&points, &lanes);
        for (i, sp) in systems.iter_mut().enumerate() {
            if let Some((_, _, f_prev, Some(st))) = carry[i] {
                // The extra coordinates continue too; rates per mesh period rescale with f_mesh.
                sp.coord0 = st.coord;
                sp.rate0 = st.rate.map(|r| r * f_prev / fm[i]);
            }
        }
        let (lanes, states, sys) = run(lanes, systems, tables)?;
        for (i, (l, st)) in lanes.iter().zip(&states).enumerate() {
            rows[i].push(output::row(
                plan,
                marches[i][s],
                us[i].direction,
                l,
                st,
                sys.get(i),
            ));
            samples[i].push(crate::sweep::poincare::rows(
                plan,
                count,
                marches[i][s],
                us[i].direction,
                l,
                st,
            ));
            carry[i] = (st.status == status::OK && st.q.is_finite() && st.v.is_finite())
                .then_some((st.q, st.v, fm[i], sys.get(i).copied()));
        }
    }
    for (i, u) in us.iter().enumerate() {
        if u.direction == Some(crate::sweep::plan::Direction::Down) {
            rows[i].reverse();
            samples[i].reverse();
        }
    }
    Ok((
        rows.into_iter().flatten().collect(),
        samples.into_iter().flatten().flatten().collect(),
    ))
}
