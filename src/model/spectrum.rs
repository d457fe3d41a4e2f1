//! The mesh orders of the running Fourier sums of x_d (`[output] spectrum_orders`): a per-run
//! list of up to [`MAX_SPECTRUM_ORDERS`] positive multiples of 0.5 (at most
//! [`MAX_SPECTRUM_ORDER`]), one `dte_amp_order<k>_um` column each (`order1p5` for halves).
//!
//! Both engines take the list as a per-run constant (the CPU kernel as a run-time value of its
//! spectrum group, the shader as pipeline constants): order k = h/2 (h the half-order index)
//! has the phasor (cos, sin)(2πkτ) = (−1)^(h·n)·(c + i s)^h at phase j/M of cycle n, with
//! (c, s) = (cos πj/M, sin πj/M) the exact half-order phasor of the table nodes. The power is
//! formed by [`phasor_power`]'s rule — squares for the powers of two, then the products over
//! h's binary digits, lowest first — which for the default orders 0.5, 1, 2, 3, 4 is exactly
//! the arithmetic the kernels had before the list was configurable.

use super::columns::{Cell, ColumnInfo, ColumnKind};
use super::metrics::{MetricColumn, Metrics};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Most orders one run may integrate (the lane state holds 2 × this many Fourier sums).
pub const MAX_SPECTRUM_ORDERS: usize = 16;
/// Highest order (half-order index 64: the powers of two of the phasor up to 2⁶).
pub const MAX_SPECTRUM_ORDER: f64 = 32.0;
/// Squarings of the half-order phasor the kernels form at most (2⁶ = 64 half orders).
pub const PHASOR_POWERS: usize = 7;

/// A run's mesh orders, as half-order indices h = 2k (1 = order 0.5), in the user's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct SpectrumOrders {
    len: u8,
    halves: [u8; MAX_SPECTRUM_ORDERS],
}

impl SpectrumOrders {
    /// The default list: 0.5, 1, 2, 3, 4 (the `dte_amp_order*_um` columns of every run before
    /// the list was configurable).
    pub const DEFAULT: Self = Self {
        len: 5,
        halves: [1, 2, 4, 6, 8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    };
    /// No orders (no spectrum sums, no order columns).
    pub const NONE: Self = Self {
        len: 0,
        halves: [0; MAX_SPECTRUM_ORDERS],
    };

    /// The list of `orders` (`field` names it in errors): up to [`MAX_SPECTRUM_ORDERS`]
    /// distinct positive multiples of 0.5, at most [`MAX_SPECTRUM_ORDER`].
    pub fn new(field: &str, orders: &[f64]) -> Result<Self> {
        if orders.len() > MAX_SPECTRUM_ORDERS {
            return Err(Error::input(
                field,
                format!("{} orders", orders.len()),
                format!("must list at most {MAX_SPECTRUM_ORDERS} orders"),
            ));
        }
        let mut s = Self::NONE;
        for (i, &k) in orders.iter().enumerate() {
            let h = 2.0 * k;
            if !(k > 0.0 && k <= MAX_SPECTRUM_ORDER && h == h.round()) {
                return Err(Error::input(
                    format!("{field}[{i}]"),
                    k,
                    format!("must be a positive multiple of 0.5, at most {MAX_SPECTRUM_ORDER}"),
                ));
            }
            let h = h as u8;
            if s.halves().contains(&h) {
                return Err(Error::input(
                    format!("{field}[{i}]"),
                    k,
                    "must not repeat an order",
                ));
            }
            s.halves[s.len as usize] = h;
            s.len += 1;
        }
        Ok(s)
    }

    /// The half-order indices h = 2k, in list order.
    pub fn halves(&self) -> &[u8] {
        &self.halves[..self.len as usize]
    }

    /// The orders k, in list order.
    pub fn orders(&self) -> impl Iterator<Item = f64> + '_ {
        self.halves().iter().map(|&h| h as f64 / 2.0)
    }

    /// Number of orders.
    pub fn len(&self) -> usize {
        self.len as usize
    }

    /// True for the empty list.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Fourier sums the kernels keep per lane: (Σ x cos, Σ x sin) per order.
    pub fn sums(&self) -> usize {
        2 * self.len()
    }

    /// Squarings the phasor powers need: 1 + the highest binary digit of the largest h.
    pub fn powers(&self) -> usize {
        self.halves()
            .iter()
            .map(|&h| 8 - h.leading_zeros() as usize)
            .max()
            .unwrap_or(0)
    }

    /// Position of half-order index `h` in the list.
    pub fn position(&self, h: u8) -> Option<usize> {
        self.halves().iter().position(|&x| x == h)
    }

    /// The pipeline constants of the shader: `SPEC_N` and the half-order indices packed four to
    /// a word (`SPEC_H0`..`SPEC_H3`, byte r % 4 of word r / 4).
    pub fn wgsl_constants(&self) -> [(&'static str, f64); 5] {
        let w = |i: usize| {
            (0..4).fold(0u32, |a, b| a | (self.halves[4 * i + b] as u32) << (8 * b)) as f64
        };
        [
            ("SPEC_N", self.len as f64),
            ("SPEC_H0", w(0)),
            ("SPEC_H1", w(1)),
            ("SPEC_H2", w(2)),
            ("SPEC_H3", w(3)),
        ]
    }
}

impl Default for SpectrumOrders {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The phasor (c + i s)^h of half-order index `h` ≥ 1 from `pow[e]` = (c + i s)^(2^e): the
/// product of the powers of h's binary digits, lowest first, each step `acc · pow[e]`
/// (kernel.rs and the shader form it the same way).
#[inline(always)]
pub fn phasor_power<T>(pow: &[(T, T); PHASOR_POWERS], h: u8) -> (T, T)
where
    T: Copy + std::ops::Mul<Output = T> + std::ops::Add<Output = T> + std::ops::Sub<Output = T>,
{
    let mut bits = h as u32;
    let mut acc = pow[bits.trailing_zeros() as usize];
    bits &= bits - 1;
    while bits != 0 {
        let (a, b) = acc;
        let (x, y) = pow[bits.trailing_zeros() as usize];
        acc = (a * x - b * y, a * y + b * x);
        bits &= bits - 1;
    }
    acc
}

/// The column name of half-order index `h` (`dte_amp_order1p5_um`).
pub fn order_column_name(h: u8) -> String {
    if h % 2 == 1 {
        format!("dte_amp_order{}p5_um", h / 2)
    } else {
        format!("dte_amp_order{}_um", h / 2)
    }
}

/// The metric column of half-order index `h` (1..=64): the default orders' columns of
/// [`super::METRICS`], the others from this module's table.
pub fn order_column(h: u8) -> Option<&'static MetricColumn> {
    let name = order_column_name(h);
    super::METRICS
        .iter()
        .chain(EXTRA_ORDER_COLUMNS.iter())
        .find(|c| c.info.name == name)
}

/// The metric columns of a run with `orders`, in output order: [`super::METRICS`] with its
/// order columns (those of the default list) replaced by the run's, at the same place.
pub fn metric_columns(orders: &SpectrumOrders) -> Vec<&'static MetricColumn> {
    let mut out = Vec::with_capacity(super::METRICS.len() + MAX_SPECTRUM_ORDERS);
    let mut placed = false;
    for c in super::METRICS {
        if super::needs_spectrum(c.info.name) {
            if !placed {
                out.extend(orders.halves().iter().filter_map(|&h| order_column(h)));
                placed = true;
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// A column of an order outside the default list.
macro_rules! oc {
    ($h:literal, $n:literal, $k:literal) => {
        MetricColumn {
            info: ColumnInfo {
                name: concat!("dte_amp_order", $n, "_um"),
                label: concat!("DTE amplitude at mesh order ", $k, " [µm]"),
                kind: ColumnKind::Number,
                doc: concat!(
                    "single-sided amplitude of x_d at ",
                    $k,
                    " times the mesh frequency (`[output] spectrum_orders`)"
                ),
            },
            response: true,
            read: |m: &Metrics| Cell::Num(m.order_amp($h)),
        }
    };
}

/// The columns of the orders 0.5..=32 outside the default list (those are in
/// [`super::METRICS`]).
pub static EXTRA_ORDER_COLUMNS: [MetricColumn; 59] = [
    oc!(3, "1p5", "1.5"),
    oc!(5, "2p5", "2.5"),
    oc!(7, "3p5", "3.5"),
    oc!(9, "4p5", "4.5"),
    oc!(10, "5", "5"),
    oc!(11, "5p5", "5.5"),
    oc!(12, "6", "6"),
    oc!(13, "6p5", "6.5"),
    oc!(14, "7", "7"),
    oc!(15, "7p5", "7.5"),
    oc!(16, "8", "8"),
    oc!(17, "8p5", "8.5"),
    oc!(18, "9", "9"),
    oc!(19, "9p5", "9.5"),
    oc!(20, "10", "10"),
    oc!(21, "10p5", "10.5"),
    oc!(22, "11", "11"),
    oc!(23, "11p5", "11.5"),
    oc!(24, "12", "12"),
    oc!(25, "12p5", "12.5"),
    oc!(26, "13", "13"),
    oc!(27, "13p5", "13.5"),
    oc!(28, "14", "14"),
    oc!(29, "14p5", "14.5"),
    oc!(30, "15", "15"),
    oc!(31, "15p5", "15.5"),
    oc!(32, "16", "16"),
    oc!(33, "16p5", "16.5"),
    oc!(34, "17", "17"),
    oc!(35, "17p5", "17.5"),
    oc!(36, "18", "18"),
    oc!(37, "18p5", "18.5"),
    oc!(38, "19", "19"),
    oc!(39, "19p5", "19.5"),
    oc!(40, "20", "20"),
    oc!(41, "20p5", "20.5"),
    oc!(42, "21", "21"),
    oc!(43, "21p5", "21.5"),
    oc!(44, "22", "22"),
    oc!(45, "22p5", "22.5"),
    oc!(46, "23", "23"),
    oc!(47, "23p5", "23.5"),
    oc!(48, "24", "24"),
    oc!(49, "24p5", "24.5"),
    oc!(50, "25", "25"),
    oc!(51, "25p5", "25.5"),
    oc!(52, "26", "26"),
    oc!(53, "26p5", "26.5"),
    oc!(54, "27", "27"),
    oc!(55, "27p5", "27.5"),
    oc!(56, "28", "28"),
    oc!(57, "28p5", "28.5"),
    oc!(58, "29", "29"),
    oc!(59, "29p5", "29.5"),
    oc!(60, "30", "30"),
    oc!(61, "30p5", "30.5"),
    oc!(62, "31", "31"),
    oc!(63, "31p5", "31.5"),
    oc!(64, "32", "32"),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_order_has_one_column_and_its_name() {
        for h in 1..=64u8 {
            let c = order_column(h).unwrap_or_else(|| panic!("h = {h}"));
            assert_eq!(c.info.name, order_column_name(h));
        }
        assert_eq!(order_column_name(3), "dte_amp_order1p5_um");
        assert_eq!(order_column_name(16), "dte_amp_order8_um");
        let d = metric_columns(&SpectrumOrders::DEFAULT);
        let all: Vec<_> = super::super::METRICS.iter().map(|c| c.info.name).collect();
        assert_eq!(d.iter().map(|c| c.info.name).collect::<Vec<_>>(), all);
    }

    #[test]
    fn lists_are_validated() {
        let o = SpectrumOrders::new("f", &[0.5, 1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(o, SpectrumOrders::DEFAULT);
        assert_eq!(o.powers(), 4);
        for bad in [
            &[0.25][..],
            &[0.0],
            &[-1.0],
            &[33.0],
            &[1.0, 1.0],
            &[f64::NAN],
        ] {
            assert!(SpectrumOrders::new("f", bad).is_err(), "{bad:?}");
        }
        let many: Vec<f64> = (1..=17).map(|h| h as f64).collect();
        assert!(SpectrumOrders::new("f", &many).is_err());
        assert!(SpectrumOrders::new("f", &many[..16]).is_ok());
    }

    /// The power rule against cos/sin of the multiple angle.
    #[test]
    fn phasor_powers_are_the_multiple_angles() {
        let t = 0.3f64;
        let mut pow = [(t.cos(), t.sin()); PHASOR_POWERS];
        for e in 1..PHASOR_POWERS {
            let (a, b) = pow[e - 1];
            pow[e] = (a * a - b * b, 2.0 * a * b);
        }
        for h in 1..=64u8 {
            let (c, s) = phasor_power(&pow, h);
            let a = h as f64 * t;
            assert!(
                (c - a.cos()).abs() < 1e-13 && (s - a.sin()).abs() < 1e-13,
                "{h}"
            );
        }
    }
}
