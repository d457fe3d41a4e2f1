//! Mesh stiffness against independent truth: the ISO/TR 6336-30 worked example, an independent
//! re-implementation of the PEM integrals by adaptive Simpson, quadrature convergence, scaling
//! laws, the table's slot convention, and the seed paper's Table 1.

use gearsweep::geometry::{MaterialSpec, PairGeometry, PairSpec};
use gearsweep::model::{resolve_mass, CaseFile};
use gearsweep::stiffness::quadrature::adaptive_simpson;
use gearsweep::stiffness::*;
use std::f64::consts::PI;
use std::path::Path;

fn spec(teeth: [u32; 2], m: f64, x: [f64; 2], b: f64) -> PairSpec {
    PairSpec {
        teeth,
        module_mm: m,
        profile_shift: x,
        pressure_angle_deg: 20.0,
        face_width_mm: b,
        helix_angle_deg: 0.0,
        center_distance_mm: None,
        addendum_coeff: 1.0,
        dedendum_coeff: 1.25,
        tool_tip_radius_coeff: 0.38,
        bore_diameter_mm: None,
    }
}

fn gp1() -> PairSpec {
    spec([18, 29], 3.0, [0.8, -0.66], 12.0)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn iso_tr_6336_30_example_1() {
    // m_n = 8, α_n = 20°, z = 17/103, x = 0.145/0, β = 15.8°, a_w = 500, rack h_fP = 1.4 m_n.
    let (mn, an, beta) = (8.0_f64, 20f64.to_radians(), 15.8f64.to_radians());
    let bb = (beta.sin() * an.cos()).asin();
    let zn = [17.0, 103.0].map(|z| z / (bb.cos().powi(2) * beta.cos()));
    assert!(
        (zn[0] - 18.905).abs() < 5e-4 && (zn[1] - 114.543).abs() < 5e-4,
        "{zn:?}"
    );
    let s = iso6336_single_stiffness(zn[0], zn[1], 0.145, 0.0, beta, 1.4, 20.0, 1.0);
    assert!(
        rel(s.theoretical_single_n_per_mm_um, 17.85584) < 5e-6,
        "{s:?}"
    );
    assert!(
        rel(s.single_stiffness_n_per_mm_um, 12.37047) < 5e-6,
        "{s:?}"
    );
    assert!((s.c_b - 0.9).abs() < 1e-12);
    // ε_α from the transverse geometry (d_a = d + 2 m_n (1 + x), no tip shortening).
    let at = (an.tan() / beta.cos()).atan();
    let mt = mn / beta.cos();
    let a = mt * 120.0 / 2.0;
    let awt = (a * at.cos() / 500.0).acos();
    let (d, x) = ([17.0 * mt, 103.0 * mt], [0.145, 0.0]);
    let g: f64 = (0..2)
        .map(|i| {
            let (da, db) = (d[i] + 2.0 * mn * (1.0 + x[i]), d[i] * at.cos());
            0.5 * (da * da - db * db).sqrt()
        })
        .sum::<f64>()
        - 500.0 * awt.sin();
    let eps = g / (PI * mt * at.cos());
    let cg = iso6336_mesh_stiffness(s.single_stiffness_n_per_mm_um, eps);
    // The example's ε_α (implied 1.54909) is not in our sources; ours is 1.54934, so c_γα agrees
    // to 1.3e-4 (4 significant digits up to the last-digit rounding).
    assert!(rel(cg, 17.46485) < 2e-4, "c_γα {cg}, ε_α {eps}");
    assert!(rel(0.85 * cg, 14.84512) < 2e-4, "c_γβ");
}

/// Independent PEM integrals, written from the reference formulas (§1.2/§1.3) and integrated by
/// adaptive Simpson; the root segment by direct integration over its height.
fn reference_tooth(geom: &PairGeometry, gear: usize, alpha1: f64, e: f64, nu: f64) -> [f64; 3] {
    let (rb, rf, a2, l) = (
        geom.base_radius_m[gear],
        geom.root_radius_m[gear],
        geom.base_half_angle_rad[gear],
        geom.face_width_m(),
    );
    let c1 = alpha1.cos();
    let s1 = alpha1.sin();
    let hx = |a: f64| a.sin() + (a2 - a) * a.cos();
    let end = if rb >= rf {
        a2
    } else {
        a2 - ((rf / rb).powi(2) - 1.0).sqrt()
    };
    let tol = 1e-22;
    let kb = adaptive_simpson(
        &|a: f64| {
            3.0 * (1.0 + c1 * ((a2 - a) * a.sin() - a.cos())).powi(2) * (a2 - a) * a.cos()
                / (2.0 * e * l * hx(a).powi(3))
        },
        -alpha1,
        end,
        tol,
    );
    let ks = adaptive_simpson(
        &|a: f64| 1.2 * (1.0 + nu) * (a2 - a) * a.cos() * c1 * c1 / (e * l * hx(a)),
        -alpha1,
        end,
        tol,
    );
    let ka = adaptive_simpson(
        &|a: f64| (a2 - a) * a.cos() * s1 * s1 / (2.0 * e * l * hx(a)),
        -alpha1,
        end,
        tol,
    );
    let mut out = [kb, ks, ka];
    if rb >= rf {
        // Rectangle of half thickness h = r_b sin α2 between the root and base sections (heights
        // y along the centre line); the load line crosses the centre line at r_b / cos α1.
        let h = rb * a2.sin();
        let (y0, y1) = ((rf * rf - h * h).sqrt(), rb * a2.cos());
        let (i, a, g) = (
            2.0 / 3.0 * h.powi(3) * l,
            2.0 * h * l,
            e / (2.0 * (1.0 + nu)),
        );
        out[0] += adaptive_simpson(
            &|y: f64| ((rb / c1 - y) * c1).powi(2) / (e * i),
            y0,
            y1,
            tol,
        );
        out[1] += 1.2 * c1 * c1 * (y1 - y0) / (g * a);
        out[2] += s1 * s1 * (y1 - y0) / (e * a);
    }
    out
}

#[test]
fn pem_matches_an_independent_simpson_integration() {
    let mat = MaterialSpec::default();
    let e = mat.youngs_modulus_gpa * 1e9;
    let opts = AnalyticalOptions {
        elasticity: Elasticity::PlaneStress,
        ..Default::default()
    };
    for s in [
        gp1(),
        spec([18, 76], 1.5, [0.8, -0.82], 12.0),
        spec([19, 48], 3.2, [0.0, 0.0], 16.0),
    ] {
        let g = PairGeometry::new(&s).unwrap();
        let m = AnalyticalModel::with_options(&g, &mat, &opts).unwrap();
        let l = g.line_of_action;
        for pos in [l.a, 0.5 * (l.a + l.b), l.c, l.d, l.e - 1e-9] {
            let c = m.pair_compliance(pos);
            let al = m.load_angles(pos);
            for (gear, tc) in [(0, c.pinion), (1, c.wheel)] {
                let r = reference_tooth(&g, gear, al[gear], e, mat.poisson_ratio);
                for (got, want) in [(tc.bending, r[0]), (tc.shear, r[1]), (tc.axial, r[2])] {
                    assert!(
                        rel(got, want) < 1e-8,
                        "{:?} gear {gear} at {pos}: {got:e} vs {want:e}",
                        s.teeth
                    );
                }
            }
        }
    }
    // Both clamping cases are exercised: GP1's wheel (z = 29, x = −0.66) has r_b > r_f.
    let g = PairGeometry::new(&gp1()).unwrap();
    let m = AnalyticalModel::new(&g, &mat).unwrap();
    assert!(!m.teeth()[0].has_root_segment() && m.teeth()[1].has_root_segment());
}

#[test]
fn quadrature_converges() {
    let mat = MaterialSpec::default();
    let g = PairGeometry::new(&gp1()).unwrap();
    let k = |n: usize, pos: f64| {
        let o = AnalyticalOptions {
            quadrature_points: n,
            ..Default::default()
        };
        AnalyticalModel::with_options(&g, &mat, &o)
            .unwrap()
            .pair_stiffness(pos)
    };
    let l = g.line_of_action;
    for pos in [l.a, l.c, l.e - 1e-9] {
        let exact = k(64, pos);
        let errs: Vec<f64> = [2, 4, 8, 16]
            .iter()
            .map(|&n| rel(k(n, pos), exact))
            .collect();
        for w in errs.windows(2) {
            assert!(
                w[1] < w[0] * 0.2 || w[1] < 1e-13,
                "not converging: {errs:?}"
            );
        }
        let e_def = rel(k(quadrature::PEM_QUADRATURE_POINTS, pos), exact);
        println!("pos {pos:e}: errors {errs:?}, default {e_def:e}");
        assert!(e_def < 1e-10, "{e_def:e}");
    }
}

#[test]
fn stiffness_scales_with_face_width_and_modulus() {
    let mat = MaterialSpec::default();
    let k = |s: &PairSpec, m: &MaterialSpec| {
        analytical_table(&PairGeometry::new(s).unwrap(), m, 64)
            .unwrap()
            .mean()
    };
    let base = k(&gp1(), &mat);
    let mut wide = gp1();
    wide.face_width_mm *= 2.0;
    assert!(rel(k(&wide, &mat), 2.0 * base) < 1e-12);
    let stiff = MaterialSpec {
        youngs_modulus_gpa: 2.0 * mat.youngs_modulus_gpa,
        ..mat.clone()
    };
    assert!(rel(k(&gp1(), &stiff), 2.0 * base) < 1e-12);
}

#[test]
fn symmetric_pair_stiffness_is_symmetric_about_the_pitch_point() {
    let mat = MaterialSpec::default();
    let g = PairGeometry::new(&spec([30, 30], 2.0, [0.2, 0.2], 10.0)).unwrap();
    let m = AnalyticalModel::new(&g, &mat).unwrap();
    let c = g.line_of_action.c;
    for d in [0.0, 1e-3, 2.5e-3, c - g.line_of_action.a] {
        assert!(rel(m.pair_stiffness(c - d), m.pair_stiffness(c + d)) < 1e-12);
    }
}

#[test]
fn table_follows_the_slot_convention() {
    let mat = MaterialSpec::default();
    let g = PairGeometry::new(&gp1()).unwrap();
    let n = 200;
    let t = analytical_table(&g, &mat, n).unwrap();
    let m = AnalyticalModel::new(&g, &mat).unwrap();
    let (pb, l) = (g.base_pitch_m, g.line_of_action);
    assert_eq!(t.len(), n);
    assert_eq!(t.pairs(), 2);
    assert!((t.position_m[0] - l.a).abs() < 1e-15);
    for i in 0..n {
        let ph = i as f64 / n as f64;
        assert!((t.phase[i] - ph).abs() < 1e-15);
        assert!((t.position_m[i] - (l.a + ph * pb)).abs() < 1e-15);
        let k = t.pair_n_per_m[i];
        assert!((k[0] - m.pair_stiffness(l.a + ph * pb)).abs() < 1e-6);
        // Double contact exactly while slot 1's point (φ + 1)p_b from A is before E: φ < ε_α − 1.
        assert_eq!(k[1] > 0.0, ph < g.contact_ratio - 1.0, "phase {ph}");
        assert_eq!(k[2], 0.0);
    }
    // Total in double contact is the parallel sum, and the table is periodic in the pair sense:
    // slot 1 at phase φ is the same tooth pair as slot 0 one period later.
    let single_at_d = m.pair_stiffness(l.d);
    assert!(rel(t.pair_n_per_m[0][1], single_at_d) < 1e-12);
    // The mean converges with the resolution.
    let fine = analytical_table(&g, &mat, 4096).unwrap();
    assert!(
        rel(
            analytical_table(&g, &mat, 1024).unwrap().mean(),
            fine.mean()
        ) < 1e-3
    );
}

#[test]
fn rejects_bad_samples_and_material() {
    let g = PairGeometry::new(&gp1()).unwrap();
    let e = analytical_table(&g, &MaterialSpec::default(), 1)
        .unwrap_err()
        .to_string();
    assert!(e.contains("at least 2 samples"), "{e}");
    let bad = MaterialSpec {
        poisson_ratio: 0.6,
        ..Default::default()
    };
    let e = analytical_table(&g, &bad, 16).unwrap_err().to_string();
    assert!(e.contains("material.poisson_ratio"), "{e}");
}

/// The seed paper's Table 1 beside gearsweep (pair files as shipped: zero-backlash centre distance).
#[test]
fn paper_table_1() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // (file, paper ε_α, paper k_m [N/µm], paper f_n [Hz])
    let paper = [("gp1", 1.54, 216.4, 4419.0), ("gp2", 1.56, 249.8, 3591.0)];
    let mut km = vec![];
    println!(
        "pair  a_w[mm]  eps(gs) eps(paper)  k_m(gs) k_m(paper) c_ga*b(ISO)  f_n(gs) f_n(paper)"
    );
    for (name, eps_p, km_p, fn_p) in paper {
        let case = CaseFile::load(&root.join(format!("sweeps/pairs/{name}.toml")), &[]).unwrap();
        let (pair, mat) = case.pair_and_material().unwrap();
        let g = PairGeometry::new(&pair).unwrap();
        let t = analytical_table(&g, &mat, 1024).unwrap();
        let iso = iso6336_method_b(&g, &mat);
        let k = t.mean();
        let mass = resolve_mass(&case.spec.dynamics, k, g.base_radius_m, || {
            g.solid_blank_inertia_kg_m2(&mat)
        })
        .unwrap();
        println!(
            "{name}  {:.3}  {:.4}  {eps_p}  {:.1}  {km_p}  {:.1}  {:.0}  {fn_p}",
            g.center_distance_m * 1e3,
            g.contact_ratio,
            k * 1e-6,
            iso.mesh_stiffness_n_per_um,
            mass.natural_frequency_hz
        );
        let k_um = k * 1e-6;
        assert!(
            rel(k_um, km_p) < 0.15,
            "{name}: k_m {k_um:.1} vs paper {km_p}"
        );
        assert!(
            rel(k_um, iso.mesh_stiffness_n_per_um) < 0.15,
            "{name}: k_m {k_um:.1} vs ISO"
        );
        // ε_α is lower than the paper's: the paper's a = 70 mm is below the zero-backlash a_w0.
        assert!(g.contact_ratio < eps_p && g.contact_ratio > 1.4);
        assert!(mass.natural_frequency_hz.is_finite() && mass.natural_frequency_hz > 0.0);
        km.push(k);
    }
    assert!(
        km[1] > km[0],
        "GP2 must be stiffer than GP1 as in the paper"
    );
}

/// The band of k_m / (ISO 6336-1 c_γα·b) the model keeps at the default bore (h_f = 2), from the
/// smallest wheel to a rack (docs/model.md, "Validity domain").
const ISO_BAND_DEFAULT_BORE: (f64, f64) = (0.95, 1.30);
/// The same over every accepted bore (d_f/7 … 0.8·d_f): ISO's solid-disc c' has no bore term,
/// Sainsot's foundation includes the blank's twist from a rigidly held bore.
const ISO_BAND_ANY_BORE: (f64, f64) = (0.45, 1.40);

/// Pinion 18, x = 0, GP1's module and face width; `bore_ratio` = d_i/d_f for both gears.
fn domain_pair(z2: u32, x2: f64, bore_ratio: Option<f64>) -> PairSpec {
    let mut s = spec([18, z2], 3.0, [0.0, x2], 12.0);
    if let Some(q) = bore_ratio {
        let g = PairGeometry::new(&s).unwrap();
        s.bore_diameter_mm = Some(g.root_radius_m.map(|r| 2e3 * r * q));
    }
    s
}

fn domain_err(s: &PairSpec) -> String {
    let mat = MaterialSpec::default();
    match PairGeometry::new(s) {
        Err(e) => e.to_string(),
        Ok(g) => analytical_table(&g, &mat, 64).unwrap_err().to_string(),
    }
}

/// k_m and ISO c_γα·b [N/µm].
fn km_and_iso(s: &PairSpec) -> (f64, f64) {
    let mat = MaterialSpec::default();
    let g = PairGeometry::new(s).unwrap();
    let k = analytical_table(&g, &mat, 1024).unwrap().mean() * 1e-6;
    (k, iso6336_method_b(&g, &mat).mesh_stiffness_n_per_um)
}

/// Issue 10 item 2: k_m from z2 = 17 to a rack and over the accepted bores, against ISO 6336-1
/// c_γα·b; monotone in z2 towards the rack limit (z2 = 100 000) and in the bore. Before the fix
/// z2 = 500/1000/2000 gave +24 %/+83 %/−96 % (Sainsot's fit evaluated at θ_f far below its range).
#[test]
fn validity_domain_from_z17_to_a_rack_and_over_the_bores() {
    use gearsweep::stiffness::fillet::{SAINSOT_H_F_MAX, SAINSOT_H_F_MIN};
    let z2s = [17u32, 20, 30, 50, 100, 200, 500, 1000, 2000, 5000];
    const RACK: u32 = 100_000;
    // d_i/d_f from the smallest accepted bore to the rim limit (just inside both ends).
    let ratios = [
        1.0 / SAINSOT_H_F_MAX * (1.0 + 1e-9),
        0.2,
        0.3,
        0.5,
        0.7,
        1.0 / SAINSOT_H_F_MIN * (1.0 - 1e-9),
    ];
    let default = 3; // 0.5·d_f, the default bore
    println!(
        "{:>7} {:>5} {:>11} {:>8} {:>10} {:>11} {:>7}   (bores: d_i/d_f on both gears; wheel's in mm)",
        "z2", "x2", "wheel_bore", "d_i/d_f", "k_m[N/um]", "ISO_cga*b", "ratio"
    );
    // z2 = 17 at x = 0 is undercut (the geometry refuses it, naming the field): the smallest
    // allowed wheel at x = 0 is 18, and 17 runs with the smallest shift that avoids undercut.
    let e = domain_err(&domain_pair(17, 0.0, None));
    assert!(
        e.contains("pair.profile_shift[1]") && e.contains("undercut"),
        "{e}"
    );
    let mut km = vec![vec![0.0; ratios.len()]; z2s.len() + 1];
    for (i, z2) in z2s.iter().copied().chain([RACK]).enumerate() {
        let x2 = if z2 == 17 { 0.01 } else { 0.0 };
        for (j, q) in ratios.iter().enumerate() {
            let s = domain_pair(z2, x2, Some(*q));
            let (k, iso) = km_and_iso(&s);
            let r = k / iso;
            println!(
                "{z2:>7} {x2:>5} {:>11.3} {q:>8.4} {k:>10.2} {iso:>11.2} {r:>7.4}",
                s.bore_diameter_mm.unwrap()[1]
            );
            km[i][j] = k;
            let band = if j == default {
                ISO_BAND_DEFAULT_BORE
            } else {
                ISO_BAND_ANY_BORE
            };
            assert!(
                r >= band.0 && r <= band.1,
                "z2 {z2}, d_i/d_f {q}: k_m {k:.2} vs ISO {iso:.2} (ratio {r:.4}) outside {band:?}"
            );
            if j == default {
                // The default bore is what `bore_diameter_mm` absent gives, bit for bit.
                let (k0, _) = km_and_iso(&domain_pair(z2, x2, None));
                assert!(rel(k0, k) < 1e-12, "{k0} vs {k}");
            }
        }
        // Larger bores (a thinner body between the rigid bore and the root) are stiffer.
        assert!(
            km[i].windows(2).all(|w| w[1] > w[0]),
            "z2 {z2}: k_m not increasing with the bore: {:?}",
            km[i]
        );
    }
    // Monotone approach to the rack limit, for every bore.
    let rack = &km[z2s.len()];
    for j in 0..ratios.len() {
        let col: Vec<f64> = km.iter().map(|r| r[j]).collect();
        assert!(
            col.windows(2).all(|w| w[1] >= w[0]),
            "d_i/d_f {}: k_m not monotone in z2: {col:?}",
            ratios[j]
        );
        let gaps: Vec<f64> = col[..z2s.len()].iter().map(|k| rack[j] - k).collect();
        assert!(gaps.windows(2).all(|w| w[1] <= w[0]), "{gaps:?}");
        // Within 0.2 % of the rack at z2 = 5000 (the gap falls as ≈ 1/z2).
        assert!(gaps[z2s.len() - 1] < 2e-3 * rack[j], "{gaps:?}");
    }
    // No bore (0) and bores just outside the accepted range are refused, naming the field.
    for z2 in z2s.iter().copied().chain([RACK]) {
        let x2 = if z2 == 17 { 0.01 } else { 0.0 };
        let e = domain_err(&domain_pair(z2, x2, Some(0.0)));
        assert!(e.contains("pair.bore_diameter_mm[0]"), "{e}");
        let e = domain_err(&domain_pair(z2, x2, Some(1.0 / SAINSOT_H_F_MAX * 0.99)));
        assert!(
            e.contains("pair.bore_diameter_mm[0]") && e.contains("h_f = r_f/r_int <= 7"),
            "{e}"
        );
        let e = domain_err(&domain_pair(z2, x2, Some(1.0 / SAINSOT_H_F_MIN * 1.01)));
        assert!(
            e.contains("pair.bore_diameter_mm[0]") && e.contains("1.25 <= h_f"),
            "{e}"
        );
    }
}

/// The reproductions: two 100 000-tooth gears and a 1 mm bore.
#[test]
fn huge_gears_work_and_out_of_fit_bores_are_refused() {
    let mat = MaterialSpec::default();
    let g = PairGeometry::new(&spec([100_000, 100_000], 3.0, [0.0, 0.0], 12.0)).unwrap();
    let k = analytical_table(&g, &mat, 256).unwrap().mean() * 1e-6;
    let iso = iso6336_method_b(&g, &mat).mesh_stiffness_n_per_um;
    println!("z = 100000/100000: k_m {k:.2} N/um, ISO c_ga*b {iso:.2} N/um");
    assert!(
        k / iso > ISO_BAND_DEFAULT_BORE.0 && k / iso < ISO_BAND_DEFAULT_BORE.1,
        "{k} vs {iso}"
    );
    let mut s = gp1();
    s.bore_diameter_mm = Some([1.0, 1.0]);
    let e = domain_err(&s);
    assert!(
        e.contains("`pair.bore_diameter_mm[0]` = 1:") && e.contains("h_f = r_f/r_int <= 7"),
        "{e}"
    );
    s.bore_diameter_mm = Some([25.65, 70.0]);
    let e = domain_err(&s);
    assert!(
        e.contains("`pair.bore_diameter_mm[1]` = 70:") && e.contains("1.25 <= h_f"),
        "{e}"
    );
}
