//! The amplitude spectrum of x_d over a case's record window (`simulate --out`'s
//! spectrum.csv).

use super::Case;
use crate::integrators::cpu::trajectory;

/// Most samples the spectrum transforms at once (64 MiB of complex f64); a longer record window
/// is sampled every d-th step, d the smallest divisor of `steps_per_mesh` that fits.
pub const SPECTRUM_MAX_SAMPLES: u64 = 1 << 22;
/// Highest mesh order written to spectrum.csv (or the Nyquist order, if lower).
pub const SPECTRUM_MAX_ORDER: f64 = 64.0;

/// The single-sided amplitude spectrum of x_d over the record window (`simulate --out`'s
/// spectrum.csv): bin k at mesh order k / `record_mesh_cycles`, so the integer orders fall on
/// bins.
#[derive(Debug, Clone, Default)]
pub struct Spectrum {
    /// Mesh order f / f_mesh of each bin.
    pub order: Vec<f64>,
    /// Frequency \[Hz\].
    pub frequency_hz: Vec<f64>,
    /// Amplitude \[µm\]: 2|X_k|/N (|X_k|/N at DC and at the Nyquist bin).
    pub amplitude_um: Vec<f64>,
    /// Record cycles (bins per mesh order).
    pub record_mesh_cycles: u32,
    /// Sampling: every `decimation`-th step (1: every step).
    pub decimation: u32,
}

impl Spectrum {
    /// The amplitude at mesh order `order` (nearest bin), if the spectrum reaches it.
    pub fn at_order(&self, order: f64) -> Option<f64> {
        let k = (order * self.record_mesh_cycles as f64).round();
        (k >= 0.0)
            .then(|| self.amplitude_um.get(k as usize).copied())
            .flatten()
    }
}

/// The sampling step of the spectrum: the smallest divisor d of `steps_per_mesh` with
/// `record_steps / d` ≤ [`SPECTRUM_MAX_SAMPLES`] (1 for every ordinary case).
pub fn spectrum_decimation(steps_per_mesh: u32, record_mesh_cycles: u32) -> u32 {
    let n = steps_per_mesh as u64 * record_mesh_cycles as u64;
    (1..=steps_per_mesh)
        .find(|&d| steps_per_mesh % d == 0 && n / d as u64 <= SPECTRUM_MAX_SAMPLES)
        .unwrap_or(steps_per_mesh)
}

/// The spectrum of x_d over the record window of the f64 CPU trajectory (x_d at every step's
/// end after the transient, like the kernels' Fourier sums), by FFT.
pub fn spectrum(case: &Case) -> Spectrum {
    let sched = case.schedule;
    let m = sched.steps_per_mesh;
    let r = sched.record_mesh_cycles;
    let d = spectrum_decimation(m, r);
    let begin = sched.record_begin();
    let n = (sched.record_steps() / d as u64) as usize;
    let mut buf: Vec<rustfft::num_complex::Complex<f64>> = Vec::with_capacity(n);
    trajectory(
        &case.lane(),
        case.system_lane().as_ref(),
        &case.trajectory_table(),
        m,
        sched.total_steps() as u32,
        d,
        |s| {
            if s.step > begin {
                buf.push(rustfft::num_complex::Complex::new(s.q, 0.0));
            }
        },
    );
    spectrum_of(&mut buf, r, case.point.mesh_frequency_hz(&case.pair), d)
}

/// The single-sided amplitude spectrum of `samples` (a whole number `record_mesh_cycles` of
/// mesh cycles), up to [`SPECTRUM_MAX_ORDER`]; transforms `samples` in place.
pub fn spectrum_of(
    samples: &mut [rustfft::num_complex::Complex<f64>],
    record_mesh_cycles: u32,
    mesh_frequency_hz: f64,
    decimation: u32,
) -> Spectrum {
    let n = samples.len();
    let mut sp = Spectrum {
        record_mesh_cycles,
        decimation,
        ..Spectrum::default()
    };
    if n == 0 || record_mesh_cycles == 0 {
        return sp;
    }
    rustfft::FftPlanner::<f64>::new()
        .plan_fft_forward(n)
        .process(samples);
    let last = (n / 2).min((SPECTRUM_MAX_ORDER * record_mesh_cycles as f64) as usize);
    for (k, x) in samples.iter().enumerate().take(last + 1) {
        let scale = if k == 0 || 2 * k == n { 1.0 } else { 2.0 };
        let order = k as f64 / record_mesh_cycles as f64;
        sp.order.push(order);
        sp.frequency_hz.push(order * mesh_frequency_hz);
        sp.amplitude_um.push(scale * x.norm() / n as f64);
    }
    sp
}

#[cfg(test)]
mod spectrum_tests {
    use super::*;
    use rustfft::num_complex::Complex;

    #[test]
    fn a_cosine_on_a_bin_has_its_amplitude_and_dc_its_mean() {
        let (r, m) = (4u32, 32u32);
        let n = (r * m) as usize;
        let mut x: Vec<Complex<f64>> = (0..n)
            .map(|j| {
                let tau = j as f64 / m as f64;
                Complex::new(
                    1.5 + 0.7 * (std::f64::consts::TAU * 3.0 * tau + 0.4).cos(),
                    0.0,
                )
            })
            .collect();
        let sp = spectrum_of(&mut x, r, 100.0, 1);
        assert!((sp.at_order(0.0).unwrap() - 1.5).abs() < 1e-12);
        assert!((sp.at_order(3.0).unwrap() - 0.7).abs() < 1e-12);
        assert!(sp.at_order(1.0).unwrap() < 1e-12);
        assert_eq!(sp.order.len(), n / 2 + 1);
        assert_eq!(sp.frequency_hz[(3 * r) as usize], 300.0);
    }

    #[test]
    fn decimation_is_one_unless_the_window_is_huge() {
        assert_eq!(spectrum_decimation(512, 100), 1);
        assert_eq!(spectrum_decimation(1 << 20, 100), 32);
    }
}
