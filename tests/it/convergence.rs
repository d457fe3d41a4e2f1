//! Convergence study of the fixed-step RK4 (printed with `--nocapture`; the README/docs quote
//! it): error of x_d after 8 mesh cycles against a 16 384-steps-per-mesh reference, for a smooth
//! case (constant stiffness), a time-varying stiffness with jumps (double/single contact), and
//! an impacting case (backlash kinks). Asserts order ≈ 4 on the smooth case and convergence
//! (error falls at least linearly) on the non-smooth ones.

use gearsweep::integrators::cpu::trajectory;
use gearsweep::model::layout::{LaneInputs, LaneParams};
use gearsweep::model::NodeTable;

fn table(m: u32, varying: bool) -> NodeTable {
    if varying {
        return gearsweep::bench::synthetic_table(m, 1.54);
    }
    NodeTable::unit_constant(m)
}

fn final_q(m: u32, varying: bool, p: LaneParams<f64>) -> f64 {
    let t = table(m, varying);
    let p = LaneParams {
        slots: t.slots,
        ..p
    };
    let mut q = 0.0;
    trajectory(&p, None, &t.data, m, 8 * m, 8 * m, |s| q = s.q);
    q
}

fn lane(omega: f64, f: f64, delta: f64, ste: f64, q0: f64) -> LaneParams<f64> {
    let inputs = LaneInputs {
        speed_ratio: omega,
        damping_ratio: 0.05,
        load_um: f,
        backlash_um: delta,
        ste_amplitude_um: ste,
        dte0_um: q0,
        velocity0: 0.0,
    };
    LaneParams::new(&inputs, 0, 1)
}

fn study(name: &str, varying: bool, p: LaneParams<f64>) -> Vec<(u32, f64)> {
    let reference = final_q(16384, varying, p);
    let rows: Vec<(u32, f64)> = [32u32, 64, 128, 256, 512, 1024]
        .iter()
        .map(|&m| (m, (final_q(m, varying, p) - reference).abs()))
        .collect();
    println!("\n{name}: |x_d(8 cycles) − x_ref| [µm]");
    println!("{:>6} {:>12} {:>7}", "M", "error", "order");
    for (i, (m, e)) in rows.iter().enumerate() {
        let order = if i > 0 {
            format!("{:.2}", (rows[i - 1].1 / e).log2())
        } else {
            "".into()
        };
        println!("{m:>6} {e:>12.3e} {order:>7}");
    }
    rows
}

#[test]
fn rk4_convergence_study() {
    // Smooth: constant stiffness, harmonic STE, never separates.
    let smooth = study(
        "smooth (constant k, STE 0.3 µm, no contact loss)",
        false,
        lane(0.8, 10.0, 20.0, 0.3, 10.0),
    );
    for w in smooth[..4].windows(2) {
        let order = (w[0].1 / w[1].1).log2();
        assert!(
            (3.6..4.4).contains(&order),
            "smooth order {order}: {smooth:?}"
        );
    }
    // Time-varying stiffness with jumps at the contact-ratio boundaries (between nodes).
    let jumps = study(
        "time-varying k with jumps (ε = 1.54), no contact loss",
        true,
        lane(0.8, 10.0, 20.0, 0.0, 10.0),
    );
    // Impacts: light load near resonance, separation and re-contact every cycle.
    let kinks = study(
        "impacting (backlash kinks, STE 0.3 µm, f = 0.5 µm)",
        false,
        lane(0.95, 0.5, 50.0, 0.3, 0.5),
    );
    for rows in [&jumps, &kinks] {
        let (first, last) = (rows[0].1, rows[rows.len() - 1].1);
        // 32× more steps must buy at least 32× (first order) in accuracy.
        assert!(last < first / 32.0, "no convergence: {rows:?}");
    }
}
