//! Profile modifications of a spur pair (`[modification]`): tip and root relief per gear, and
//! the unloaded gap they open between the flanks of a tooth pair along the path of contact.
//!
//! Coordinates: s is the contact position on the path of contact measured from A (start of
//! engagement, the wheel's tip), 0 ≤ s ≤ g_α; the pinion drives, so contact runs A → E.
//! - pinion tip relief acts at the end of the path: g_α − L_a1 ≤ s ≤ g_α, C_a1·(u)^p with
//!   u = (s − (g_α − L_a1))/L_a1;
//! - wheel tip relief at the start: 0 ≤ s ≤ L_a2, u = (L_a2 − s)/L_a2;
//! - root relief is the mirror image on the mating flank: the pinion's root meets the wheel's
//!   tip at A (zone 0 ≤ s ≤ L_f1), the wheel's root meets the pinion's tip at E
//!   (g_α − L_f2 ≤ s ≤ g_α).
//!
//! The gap of a pair at s is the sum of the four reliefs (each measured normal to the involute in
//! the transverse plane, i.e. along the line of action). A relief *delays* contact: a pair with
//! gap e carries load only once the approach x exceeds e. In the dynamics' node table (where a
//! per-slot value e_j enters as g(q + e_j), the convention of a user `ste_table`) the relief
//! therefore enters as −gap.
//!
//! Lengths are roll lengths on the path of contact (not radial heights); `"long"` is
//! (ε_α − 1)·p_b (to the nearer point of single contact, B or D) and `"short"` half of that.

use crate::error::{Error, Result};
use crate::geometry::PairGeometry;
use serde::{de, Deserialize, Serialize};
use std::fmt;

/// A value given once for both gears or as `[pinion, wheel]`.
///
/// Deserialized by hand (not `#[serde(untagged)]`), so a wrong value reads as what was expected
/// ("a pair [pinion, wheel]", "\"long\" or \"short\"") instead of "did not match any variant".
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum PerGear<T> {
    /// `[pinion, wheel]`.
    Each([T; 2]),
    /// One value for both gears.
    Both(T),
}

impl<T: Copy> PerGear<T> {
    /// `[pinion, wheel]`.
    pub fn get(&self) -> [T; 2] {
        match *self {
            PerGear::Each(v) => v,
            PerGear::Both(v) => [v, v],
        }
    }
}

/// A relief length: millimetres on the path of contact, or `"long"` / `"short"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ReliefLength {
    /// Length on the path of contact \[mm\].
    Mm(f64),
    /// `"long"` or `"short"`.
    Named(NamedLength),
}

/// The named relief lengths.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NamedLength {
    /// L = (ε_α − 1)·p_b: the relief starts at the point of single contact.
    Long,
    /// L = (ε_α − 1)·p_b / 2.
    Short,
}

/// The relief shape: C(u) = C·u^p.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ReliefShape {
    /// p = 1.
    #[default]
    Linear,
    /// p = 2 (tangent to the involute at the start of the relief).
    Parabolic,
}

/// One TOML scalar, before it is read as an amount or a length.
enum Scalar {
    Num(f64),
    Str(String),
}

impl<'de> Deserialize<'de> for Scalar {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl de::Visitor<'_> for V {
            type Value = Scalar;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or a string")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<Scalar, E> {
                Ok(Scalar::Num(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<Scalar, E> {
                Ok(Scalar::Num(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<Scalar, E> {
                Ok(Scalar::Num(v as f64))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<Scalar, E> {
                Ok(Scalar::Str(v.to_owned()))
            }
        }
        d.deserialize_any(V)
    }
}

/// A per-gear value's element type: what one scalar may be.
trait GearValue: Sized {
    /// What a value of this type is, for messages.
    const EXPECTING: &'static str;
    /// Reads one scalar, or says why it cannot be one.
    fn from_scalar(s: Scalar) -> std::result::Result<Self, String>;
}

impl GearValue for f64 {
    const EXPECTING: &'static str = "a number [µm]";
    fn from_scalar(s: Scalar) -> std::result::Result<Self, String> {
        match s {
            Scalar::Num(v) => Ok(v),
            Scalar::Str(v) => Err(format!("\"{v}\" is not a number: expected a number [µm]")),
        }
    }
}

impl GearValue for ReliefLength {
    const EXPECTING: &'static str = "a length [mm] or \"long\" / \"short\"";
    fn from_scalar(s: Scalar) -> std::result::Result<Self, String> {
        match s {
            Scalar::Num(v) => Ok(ReliefLength::Mm(v)),
            Scalar::Str(v) if v == "long" => Ok(ReliefLength::Named(NamedLength::Long)),
            Scalar::Str(v) if v == "short" => Ok(ReliefLength::Named(NamedLength::Short)),
            Scalar::Str(v) => Err(format!(
                "unknown relief length \"{v}\": expected a length in mm, \"long\" or \"short\""
            )),
        }
    }
}

impl<'de> Deserialize<'de> for ReliefLength {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        ReliefLength::from_scalar(Scalar::deserialize(d)?).map_err(de::Error::custom)
    }
}

impl<'de, T: GearValue> Deserialize<'de> for PerGear<T> {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: GearValue> de::Visitor<'de> for V<T> {
            type Value = PerGear<T>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(
                    f,
                    "{} for both gears, or a pair [pinion, wheel]",
                    T::EXPECTING
                )
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<Self::Value, E> {
                T::from_scalar(Scalar::Num(v))
                    .map(PerGear::Both)
                    .map_err(E::custom)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<Self::Value, E> {
                self.visit_f64(v as f64)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<Self::Value, E> {
                self.visit_f64(v as f64)
            }
            fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<Self::Value, E> {
                T::from_scalar(Scalar::Str(v.to_owned()))
                    .map(PerGear::Both)
                    .map_err(E::custom)
            }
            fn visit_seq<A: de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> std::result::Result<Self::Value, A::Error> {
                let mut items = Vec::new();
                while let Some(s) = seq.next_element::<Scalar>()? {
                    items.push(T::from_scalar(s).map_err(de::Error::custom)?);
                }
                let n = items.len();
                match <[T; 2]>::try_from(items) {
                    Ok(pair) => Ok(PerGear::Each(pair)),
                    Err(_) => Err(de::Error::custom(format!(
                        "a list of {n} values: expected one value for both gears or a pair [pinion, wheel]"
                    ))),
                }
            }
        }
        d.deserialize_any(V(std::marker::PhantomData))
    }
}

impl<'de> Deserialize<'de> for ReliefShape {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl de::Visitor<'_> for V {
            type Value = ReliefShape;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("\"linear\" or \"parabolic\"")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<ReliefShape, E> {
                match v {
                    "linear" => Ok(ReliefShape::Linear),
                    "parabolic" => Ok(ReliefShape::Parabolic),
                    _ => Err(E::custom(format!(
                        "unknown relief shape \"{v}\": expected \"linear\" or \"parabolic\""
                    ))),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// `[modification]`: profile relief per gear. Amounts in µm, lengths in mm on the path of
/// contact (or `"long"`/`"short"`); a length left out with an amount given means `"long"`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModificationSpec {
    /// Tip relief C_a \[µm\], `[pinion, wheel]` or one value for both.
    pub tip_relief_um: Option<PerGear<f64>>,
    /// Tip relief length L_a on the path of contact \[mm\] or `"long"`/`"short"`.
    pub tip_relief_length_mm: Option<PerGear<ReliefLength>>,
    /// `"linear"` (default) or `"parabolic"`, for tip and root relief.
    pub relief_shape: Option<ReliefShape>,
    /// Root relief C_f \[µm\].
    pub root_relief_um: Option<PerGear<f64>>,
    /// Root relief length L_f on the path of contact \[mm\] or `"long"`/`"short"`.
    pub root_relief_length_mm: Option<PerGear<ReliefLength>>,
}

/// One relief, resolved: amount \[µm\], length on the path \[m\], exponent p.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Relief {
    /// Material removed at the end of the flank \[µm\].
    pub amount_um: f64,
    /// Length of the relief zone on the path of contact \[m\].
    pub length_m: f64,
    /// Shape exponent p (1 linear, 2 parabolic).
    pub exponent: i32,
}

impl Relief {
    const NONE: Relief = Relief {
        amount_um: 0.0,
        length_m: 0.0,
        exponent: 1,
    };

    /// The relief at depth `d` \[m\] into the zone (d = 0 at the zone's start, L at the flank's end).
    fn at_depth(&self, d: f64) -> f64 {
        if self.amount_um == 0.0 || d <= 0.0 {
            return 0.0;
        }
        let u = (d / self.length_m).min(1.0);
        self.amount_um * if self.exponent == 2 { u * u } else { u }
    }
}

/// The profile modifications of a pair, resolved against its geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct ReliefProfile {
    /// Tip relief `[pinion, wheel]`.
    pub tip: [Relief; 2],
    /// Root relief `[pinion, wheel]`.
    pub root: [Relief; 2],
    /// Path of contact g_α \[m\].
    pub path_length_m: f64,
    /// Base pitch p_b \[m\].
    pub base_pitch_m: f64,
}

fn named(field: &str, gear: usize) -> String {
    format!("modification.{field}[{gear}]")
}

fn resolve_amounts(field: &str, v: Option<PerGear<f64>>, geom: &PairGeometry) -> Result<[f64; 2]> {
    let a = v.map_or([0.0; 2], |v| v.get());
    // The whole depth of the tooth, (h_aP* + h_fP*) m_n: no relief removes more than that.
    let s = &geom.spec;
    let depth_um = (s.addendum_coeff + s.dedendum_coeff) * s.module_mm * 1e3;
    for (g, x) in a.iter().enumerate() {
        if !x.is_finite() || *x < 0.0 {
            return Err(Error::input(
                named(field, g),
                x,
                "a relief amount is material removed: it must be a finite number >= 0",
            ));
        }
        crate::validity::check(&named(field, g), *x)?;
        if *x > depth_um {
            return Err(Error::input(
                named(field, g),
                crate::error::num(*x),
                format!(
                    "a relief larger than the tooth: it must not exceed the whole depth of the tooth (h_aP* + h_fP*) m_n = {depth_um:.1} µm"
                ),
            ));
        }
    }
    Ok(a)
}

impl ReliefProfile {
    /// Resolves `spec` for `geom`. Rejects negative or non-finite amounts, lengths ≤ 0 and relief
    /// zones longer than the path of contact, naming the rule.
    pub fn resolve(spec: &ModificationSpec, geom: &PairGeometry) -> Result<Self> {
        let g = geom.line_of_action.length();
        let pb = geom.base_pitch_m;
        let long = (geom.contact_ratio - 1.0) * pb;
        let exponent = match spec.relief_shape.unwrap_or_default() {
            ReliefShape::Linear => 1,
            ReliefShape::Parabolic => 2,
        };
        let lengths = |field: &str, v: Option<PerGear<ReliefLength>>| -> Result<[f64; 2]> {
            let l = v.map_or([ReliefLength::Named(NamedLength::Long); 2], |v| v.get());
            let mut out = [0.0; 2];
            for gear in 0..2 {
                out[gear] = match l[gear] {
                    ReliefLength::Named(NamedLength::Long) => long,
                    ReliefLength::Named(NamedLength::Short) => 0.5 * long,
                    ReliefLength::Mm(mm) => {
                        if !mm.is_finite() || mm <= 0.0 {
                            return Err(Error::input(
                                named(field, gear),
                                mm,
                                "a relief length must be a finite number > 0 [mm]",
                            ));
                        }
                        if mm * 1e-3 > g * (1.0 + 1e-12) {
                            return Err(Error::input(
                                named(field, gear),
                                mm,
                                format!(
                                    "the relief zone must not be longer than the path of contact \
                                     g_alpha = {:.4} mm",
                                    g * 1e3
                                ),
                            ));
                        }
                        mm * 1e-3
                    }
                };
            }
            Ok(out)
        };
        let tip_c = resolve_amounts("tip_relief_um", spec.tip_relief_um, geom)?;
        let root_c = resolve_amounts("root_relief_um", spec.root_relief_um, geom)?;
        let tip_l = lengths("tip_relief_length_mm", spec.tip_relief_length_mm)?;
        let root_l = lengths("root_relief_length_mm", spec.root_relief_length_mm)?;
        // On one flank the tip relief and the root relief must leave each other room: the
        // pinion's tip zone ends the path (g_α − L_a1 … g_α), its root zone starts it (0 … L_f1);
        // the wheel's tip zone starts it (0 … L_a2), its root zone ends it (g_α − L_f2 … g_α).
        for gear in 0..2 {
            if tip_c[gear] > 0.0
                && root_c[gear] > 0.0
                && tip_l[gear] + root_l[gear] > g * (1.0 + 1e-12)
            {
                return Err(Error::input(
                    format!("modification.root_relief_length_mm[{gear}]"),
                    format!("{:.4} mm", root_l[gear] * 1e3),
                    format!(
                        "the tip and root relief zones of the {} overlap on the path of contact: L_a + L_f = {:.4} + {:.4} mm must not exceed g_alpha = {:.4} mm",
                        if gear == 0 { "pinion" } else { "wheel" },
                        tip_l[gear] * 1e3,
                        root_l[gear] * 1e3,
                        g * 1e3
                    ),
                ));
            }
        }
        let mk = |c: [f64; 2], l: [f64; 2]| {
            std::array::from_fn(|i| Relief {
                amount_um: c[i],
                length_m: l[i],
                exponent,
            })
        };
        Ok(ReliefProfile {
            tip: mk(tip_c, tip_l),
            root: mk(root_c, root_l),
            path_length_m: g,
            base_pitch_m: pb,
        })
    }

    /// No modification (every gap zero).
    pub fn none(geom: &PairGeometry) -> Self {
        ReliefProfile {
            tip: [Relief::NONE; 2],
            root: [Relief::NONE; 2],
            path_length_m: geom.line_of_action.length(),
            base_pitch_m: geom.base_pitch_m,
        }
    }

    /// True when every relief amount is zero.
    pub fn is_zero(&self) -> bool {
        self.tip
            .iter()
            .chain(&self.root)
            .all(|r| r.amount_um == 0.0)
    }

    /// The tip relief amounts C_a `[pinion, wheel]` \[µm\] (what ISO 6336-1's K_v calls C_a).
    pub fn tip_relief_um(&self) -> [f64; 2] {
        [self.tip[0].amount_um, self.tip[1].amount_um]
    }

    /// The unloaded gap of a tooth pair in contact at `s` \[m\] from A \[µm\] (clamped to the
    /// path of contact, so a slot just outside it keeps its end value).
    pub fn gap_um(&self, s: f64) -> f64 {
        let g = self.path_length_m;
        let s = s.clamp(0.0, g);
        let [tp, tw] = self.tip;
        let [rp, rw] = self.root;
        tp.at_depth(s - (g - tp.length_m))
            + tw.at_depth(tw.length_m - s)
            + rp.at_depth(rp.length_m - s)
            + rw.at_depth(s - (g - rw.length_m))
    }

    /// The gap of each slot at mesh phase `phase` (slot j at s = (φ + j)·p_b from A) \[µm\].
    pub fn slot_gaps_um(&self, phase: f64) -> [f64; super::MAX_PAIRS] {
        std::array::from_fn(|j| self.gap_um((phase + j as f64) * self.base_pitch_m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(c: [f64; 2], l: [f64; 2], p: i32) -> ReliefProfile {
        ReliefProfile {
            tip: std::array::from_fn(|i| Relief {
                amount_um: c[i],
                length_m: l[i],
                exponent: p,
            }),
            root: [Relief::NONE; 2],
            path_length_m: 1.6,
            base_pitch_m: 1.0,
        }
    }

    #[test]
    fn linear_and_parabolic_relief_shapes() {
        let r = profile([2.0, 3.0], [0.6, 0.3], 1);
        assert_eq!(r.gap_um(0.8), 0.0);
        assert!((r.gap_um(1.6) - 2.0).abs() < 1e-12);
        assert!((r.gap_um(1.3) - 1.0).abs() < 1e-12);
        assert!((r.gap_um(0.0) - 3.0).abs() < 1e-12);
        assert!((r.gap_um(0.15) - 1.5).abs() < 1e-12);
        assert!((r.gap_um(2.0) - 2.0).abs() < 1e-12, "clamped beyond E");
        let q = profile([2.0, 0.0], [0.6, 0.3], 2);
        assert!((q.gap_um(1.3) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn per_gear_values_parse() {
        let m: ModificationSpec = toml::from_str(
            "tip_relief_um = 12\ntip_relief_length_mm = [\"long\", 1.5]\nrelief_shape = \"parabolic\"",
        )
        .unwrap();
        assert_eq!(m.tip_relief_um.unwrap().get(), [12.0, 12.0]);
        assert_eq!(
            m.tip_relief_length_mm.unwrap().get(),
            [
                ReliefLength::Named(NamedLength::Long),
                ReliefLength::Mm(1.5)
            ]
        );
        assert!(toml::from_str::<ModificationSpec>("tip_relief = 1").is_err());
    }
}
