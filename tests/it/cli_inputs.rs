//! Issue 10, the remaining hardening items: `[pair]` errors that name the key (7), `--set`
//! overriding every value (8), messages without Rust debug text and with the right field (9),
//! a transient that scales with the slowest decay (15), divergence relative to the case's own
//! scales (16), maps redrawn on resume (17), and the smaller items (18).

use super::common::{gearsweep, repo};
use std::path::Path;

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Bad input: exit 2, and every `want` in the message.
fn refused(args: &[&str], want: &[&str]) -> String {
    let o = gearsweep(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    for w in want {
        assert!(e.contains(w), "{args:?}: want {w:?} in: {e}");
    }
    e
}

const PAIR: &str = "[pair]\nteeth = [18, 29]\nmodule_mm = 3.0\nface_width_mm = 12.0\n";

/// Item 7: an error inside `[pair]` names its key, whether the pair is inline or a pair file.
#[test]
fn pair_errors_name_the_key() {
    let dir = tempfile::tempdir().unwrap();
    for (body, want) in [
        ("foo = 1\n", ["`pair.foo`", "unknown key"]),
        ("teeth = \"x\"\n", ["string \"x\"", "pair.teeth"]),
        ("teeth = [-18, 29]\n", ["-18", "pair.teeth"]),
        ("teeth = [18, 29, 3]\n", ["length 3", "pair.teeth"]),
        ("module_mm = \"3\"\n", ["string \"3\"", "pair.module_mm"]),
    ] {
        // Replace the key when it is one of PAIR's, else add it.
        let key = body.split(' ').next().unwrap();
        let mut text: String = PAIR
            .lines()
            .filter(|l| !l.starts_with(&format!("{key} ")))
            .map(|l| format!("{l}\n"))
            .collect();
        text.push_str(body);
        let inline = write(dir.path(), "inline.toml", &text);
        let e = refused(&["simulate", &inline], &want);
        assert!(!e.contains("untagged") && !e.contains("variant"), "{e}");
        // The same pair as a pair file named by a case.
        write(dir.path(), "pf.toml", &text);
        let case = write(dir.path(), "case.toml", "pair = \"pf.toml\"\n");
        let e = refused(&["simulate", &case], &want);
        assert!(e.contains("pf.toml") && !e.contains("untagged"), "{e}");
    }
    let case = write(dir.path(), "n.toml", "pair = 3\n");
    refused(
        &["simulate", &case],
        &["`pair` = 3", "[pair] table or the path"],
    );
}

fn json(args: &[&str]) -> serde_json::Value {
    let o = gearsweep(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).expect("one JSON object")
}

/// Item 8: `--set` overrides every value: `pair.*` on a file that names a pair file, the
/// speed whatever the file's unit, bare names as in `[sweep]`; its mistakes are blamed on
/// `--set`; a value with a newline is refused, not truncated.
#[test]
fn set_overrides_every_value_and_owns_its_mistakes() {
    let fig06 = repo("sweeps/paper/fig06.toml");
    let fig06 = fig06.to_str().unwrap();
    let base = json(&["simulate", fig06, "--json"]);
    let k0 = base["mean_mesh_stiffness_n_per_um"].as_f64().unwrap();
    // fig06 names ../pairs/gp1.toml: the pair is written inline, then overridden.
    let wide = json(&[
        "simulate",
        fig06,
        "--json",
        "--set",
        "pair.face_width_mm=20",
    ]);
    let k = wide["mean_mesh_stiffness_n_per_um"].as_f64().unwrap();
    assert!((k / k0 - 20.0 / 12.0).abs() < 0.02, "k_m {k0} -> {k}");
    let one = json(&[
        "simulate",
        fig06,
        "--json",
        "--set",
        "pair.profile_shift[1]=-0.5",
    ]);
    assert_ne!(
        one["mean_mesh_stiffness_n_per_um"],
        base["mean_mesh_stiffness_n_per_um"]
    );
    // The file gives pinion_speed_rad_s = 50: a speed ratio replaces it.
    let fast = json(&[
        "simulate",
        fig06,
        "--json",
        "--set",
        "operating.speed_ratio=0.95",
    ]);
    assert!((fast["speed_ratio"].as_f64().unwrap() - 0.95).abs() < 1e-12);
    // A mass override replaces the file's natural frequency the same way.
    let m = json(&[
        "simulate",
        fig06,
        "--json",
        "--set",
        "dynamics.equivalent_mass_kg=0.5",
    ]);
    assert_eq!(m["equivalent_mass_kg"].as_f64(), Some(0.5));
    // Bare names, as [sweep] takes them.
    let b = json(&["simulate", fig06, "--json", "--set", "backlash_um=3"]);
    assert_eq!(b["backlash_um"].as_f64(), Some(3.0));
    let b = json(&[
        "simulate",
        fig06,
        "--json",
        "--set",
        "profile_shift=[0.5, -0.5]",
    ]);
    assert_ne!(
        b["mean_mesh_stiffness_n_per_um"],
        base["mean_mesh_stiffness_n_per_um"]
    );
    let small = super::common::fixture("small.toml");
    let small = small.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let out = out.to_str().unwrap();
    refused(
        &[
            "sweep",
            small,
            "--out",
            out,
            "--dry-run",
            "--set",
            "damping_ratio=-1",
        ],
        &["dynamics.damping_ratio", "-1", ">= 0"],
    );
    // Mistakes are blamed on --set, not on the file.
    for (set, want) in [
        ("operating.foo=1", "operating.foo = 1: unknown key"),
        ("operating.backlash_um=abc", "string \"abc\""),
        ("operating.backlash_um.x=1", "operating.backlash_um"),
        ("nosuch=1", "neither a dotted path"),
        ("operating.backlash_um=40\nfoo = 1", "one line"),
    ] {
        let e = refused(&["simulate", fig06, "--set", set], &[want]);
        assert!(e.contains("`--set` = "), "{set:?}: {e}");
        assert!(!e.contains("fig06.toml"), "{set:?} blamed on the file: {e}");
        let e = refused(
            &["sweep", small, "--out", out, "--set", set],
            &[want, "`--set` = "],
        );
        assert!(!e.contains("small.toml"), "{set:?} blamed on the file: {e}");
    }
    assert!(!Path::new(out).exists(), "a refused run wrote {out}");
}

/// Item 9: messages without Rust debug text, values in the user's units, the right field,
/// the OS error once with the file that named the missing one, `simulate` on a sweep file.
#[test]
fn messages_name_the_right_field_in_user_units() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let gp1 = repo("sweeps/pairs/gp1.toml");
    let gp1 = gp1.to_str().unwrap();
    let no_debug = |e: &str| {
        for bad in ["StringRecord", "RadPerS", "Ratio(", "Some(", "[inf"] {
            assert!(!e.contains(bad), "debug text {bad:?} in: {e}");
        }
    };
    // The right field.
    let e = refused(
        &["simulate", gp1, "--set", "pair.pressure_angle_deg=44.9"],
        &["pair.pressure_angle_deg", "44.9", "32.14"],
    );
    assert!(!e.contains("tool_tip_radius_coeff"), "{e}");
    let e = refused(
        &[
            "simulate",
            gp1,
            "--set",
            "material.youngs_modulus_gpa=1e300",
        ],
        &["material.youngs_modulus_gpa", "= 1e300", "GPa"],
    );
    assert!(!e.contains("stiffness table"), "{e}");
    no_debug(&e);
    let e = refused(&["bench", "--steps", "0"], &["--steps", "= 0"]);
    assert!(!e.contains("record_mesh_cycles"), "{e}");
    // A table's header and a negative stiffness: no debug text, N/µm.
    write(d, "bad.csv", "a,b\n0,1\n");
    let case = |name: &str, table: &str| {
        write(
            d,
            name,
            &format!("pair = \"{gp1}\"\n[operating]\nspeed_ratio = 0.5\n[stiffness]\nmodel = \"table\"\ntable = \"{table}\"\n"),
        )
    };
    let e = refused(
        &["simulate", &case("c1.toml", "bad.csv")],
        &["mesh_phase", "a,b"],
    );
    no_debug(&e);
    let mut k = String::from(
        "mesh_phase,position_mm,pair1_n_per_um,pair2_n_per_um,pair3_n_per_um,total_n_per_um\n",
    );
    k += "0.0,,100.0,-40.5,0,59.5\n0.5,,100.0,0,0,100.0\n";
    write(d, "neg.csv", &k);
    let e = refused(
        &["simulate", &case("c2.toml", "neg.csv")],
        &["neg.csv row 1", "-40.5", "N/µm", ">= 0"],
    );
    assert!(!e.contains("40500000"), "N/m in: {e}");
    // A missing file: the OS error once, the file and field that named it.
    let e = refused(
        &["simulate", &case("c3.toml", "nope.csv")],
        &["stiffness.table", "c3.toml", "nope.csv"],
    );
    assert_eq!(e.matches("os error").count(), 1, "{e}");
    let c4 = write(
        d,
        "c4.toml",
        "pair = \"nope.toml\"\n[operating]\nspeed_ratio = 0.5\n",
    );
    let e = refused(&["simulate", &c4], &["`pair`", "c4.toml", "nope.toml"]);
    assert_eq!(e.matches("os error").count(), 1, "{e}");
    let c5 = write(
        d,
        "c5.toml",
        &format!("pair = \"{gp1}\"\n[operating]\nspeed_ratio = 0.5\n[excitation]\nste_table = \"nope.csv\"\n"),
    );
    let e = refused(&["simulate", &c5], &["excitation.ste_table", "c5.toml"]);
    assert_eq!(e.matches("os error").count(), 1, "{e}");
    let e = refused(
        &["simulate", d.join("none.toml").to_str().unwrap()],
        &["none.toml"],
    );
    assert_eq!(e.matches("os error").count(), 1, "{e}");
    // Two speeds in a file: words, not enum debug prints.
    let c6 = write(
        d,
        "c6.toml",
        &format!("pair = \"{gp1}\"\n[operating]\nspeed_ratio = 0.5\npinion_speed_rad_s = 500\n"),
    );
    let e = refused(&["simulate", &c6], &["only one of"]);
    no_debug(&e);
    // A sweep file given to simulate.
    let q = repo("sweeps/quickstart.toml");
    refused(
        &["simulate", q.to_str().unwrap()],
        &["sweep file", "gearsweep sweep"],
    );
}

/// Item 15: the default transient covers 14 e-folds of the slowest free decay (Ω/(2πξ) mesh
/// cycles each); a user-set transient that is shorter is kept, with a warning in the output
/// and in run.json.
#[test]
fn the_default_transient_scales_with_the_slowest_decay() {
    let fig06 = repo("sweeps/paper/fig06.toml");
    let fig06 = fig06.to_str().unwrap();
    let fast = "operating.pinion_speed_rad_s=300000";
    let o = gearsweep(&["simulate", fig06, "--json", "--set", fast]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let omega = v["speed_ratio"].as_f64().unwrap();
    let need = (14.0 * omega / (2.0 * std::f64::consts::PI * 0.12)).ceil();
    assert_eq!(v["transient_mesh_cycles"].as_f64(), Some(need), "{v}");
    assert_eq!(v["regime"], "no_impact", "{v}");
    assert!(v["dte_pp_um"].as_f64().unwrap() < 1e-3, "{v}");
    assert!(v.get("warnings").is_none() && !stderr(&o).contains("warning"));
    // The shipped case at its own speed keeps the 200-cycle default.
    let v = json(&["simulate", fig06, "--json"]);
    assert_eq!(v["transient_mesh_cycles"], 200);
    // A user-set transient that is too short: kept, and said.
    let set = "integration.transient_mesh_cycles=200";
    let o = gearsweep(&["simulate", fig06, "--json", "--set", fast, "--set", set]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["transient_mesh_cycles"], 200);
    let w = v["warnings"][0].as_str().unwrap_or_default();
    assert!(
        w.contains("transient_mesh_cycles = 200") && w.contains(&format!("{need}")),
        "{v}"
    );
    assert!(stderr(&o).contains("warning: transient_mesh_cycles = 200"));
    // In a sweep: stderr and run.json.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let small = super::common::fixture("small.toml");
    let o = gearsweep(&[
        "sweep",
        small.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--set",
        "integration.transient_mesh_cycles=10",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: transient_mesh_cycles = 10"),
        "{}",
        stderr(&o)
    );
    let rj: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
    assert!(
        rj["warnings"][0]
            .as_str()
            .unwrap()
            .contains("transient_mesh_cycles = 10"),
        "{rj}"
    );
}

/// Item 16: divergence is relative to the lane's scales (static deflection, backlash, STE):
/// a whole case scaled by 1e6 (load, backlash and STE amplitude; the equation is homogeneous
/// in them) is a large stable response, not diverged, and scales; a parametrically unstable
/// lane still diverges. Both engines (the GPU one where an adapter exists).
#[test]
fn divergence_is_relative_to_the_lanes_own_scales() {
    let dir = tempfile::tempdir().unwrap();
    let gp1 = repo("sweeps/pairs/gp1.toml");
    let case = |name: &str, scale: f64| {
        write(
            dir.path(),
            name,
            &format!(
                "pair = {:?}\n[dynamics]\ndamping_ratio = 0.12\nnatural_frequency_hz = 4419.0\n\
                 [operating]\nspeed_ratio = 0.8\nload_n_per_mm = {:e}\nbacklash_um = {:e}\n\
                 [excitation]\nste_amplitude_um = {:e}\n",
                gp1.to_str().unwrap(),
                10.0 * scale,
                20.0 * scale,
                2.0 * scale
            ),
        )
    };
    let small = case("s.toml", 1.0);
    // As large as the inputs' validity ranges allow (line load ≤ 1e5 N/mm, STE ≤ 1e4 µm).
    let scale = 4e3;
    let big = case("b.toml", scale);
    let unstable = write(
        dir.path(),
        "u.toml",
        &format!(
            "pair = {:?}\n[dynamics]\ndamping_ratio = 0.0\nnatural_frequency_hz = 4419.0\n[operating]\nspeed_ratio = 2.0\nbacklash_um = 0.0\n",
            gp1.to_str().unwrap()
        ),
    );
    let mut engines = vec![("cpu", 1e-6)];
    if super::common::have_gpu() {
        engines.push(("gpu", 1e-3));
    }
    for (backend, tol) in engines {
        let s = json(&["simulate", &small, "--json", "--backend", backend]);
        let b = json(&["simulate", &big, "--json", "--backend", backend]);
        assert_eq!(b["converged"], true, "{backend}: {b}");
        let pp = |v: &serde_json::Value| v["dte_pp_um"].as_f64().unwrap();
        assert!(
            pp(&b) > 1e4,
            "{backend}: a response of centimetres, still converged: {b}"
        );
        assert!(
            (pp(&b) / pp(&s) / scale - 1.0).abs() < tol,
            "{backend}: {} vs {}",
            pp(&b),
            pp(&s)
        );
        assert_eq!(b["regime"], s["regime"], "{backend}");
        let o = gearsweep(&["simulate", &unstable, "--json", "--backend", backend]);
        assert_eq!(o.status.code(), Some(3), "{backend}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["converged"], false, "{backend}");
    }
}

fn small_sweep(dir: &Path, extra: &str) -> String {
    let text = std::fs::read_to_string(super::common::fixture("small.toml")).unwrap();
    write(dir, "sm.toml", &(text + extra))
}

fn sweep(file: &str, out: &Path, more: &[&str]) -> std::process::Output {
    let mut a = vec![
        "sweep",
        file,
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ];
    a.extend_from_slice(more);
    gearsweep(&a)
}

/// Item 17 (its last point): resuming a complete run after editing only `[[output.map]]`
/// draws the new maps (and records them in run.json).
#[test]
fn resuming_a_complete_run_draws_edited_maps() {
    let dir = tempfile::tempdir().unwrap();
    let file = small_sweep(dir.path(), "");
    let out = dir.path().join("o");
    let o = sweep(&file, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let results = std::fs::read(out.join("results.csv")).unwrap();
    let n_maps = std::fs::read_dir(out.join("maps")).unwrap().count();
    small_sweep(
        dir.path(),
        "\n[[output.map]]\nx = \"speed_ratio\"\ny = \"backlash_um\"\nmetric = \"dynamic_factor\"\nwhere = { load_n_per_mm = 50 }\n",
    );
    let o = sweep(&file, &out, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let maps: Vec<String> = std::fs::read_dir(out.join("maps"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(maps.len() > n_maps, "{maps:?}");
    assert!(
        maps.iter()
            .any(|m| m.contains("dynamic_factor") && m.ends_with(".png")),
        "{maps:?}"
    );
    assert_eq!(
        std::fs::read(out.join("results.csv")).unwrap(),
        results,
        "nothing recomputed"
    );
    let rj: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(rj["sweep"]["maps"].as_array().unwrap().len(), 2, "{rj}");
}

/// Item 18: `simulate --out` into a sweep directory is refused; a complete run's corrupt
/// run.json is rewritten on resume; the load-speed map's comment has the loads the right way.
#[test]
fn smaller_items_of_issue_10() {
    let dir = tempfile::tempdir().unwrap();
    let file = small_sweep(dir.path(), "");
    let out = dir.path().join("o");
    let o = sweep(&file, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let fig06 = repo("sweeps/paper/fig06.toml");
    let listing = |p: &Path| {
        let mut v: Vec<String> = walk(p);
        v.sort();
        v
    };
    let before = listing(&out);
    for target in [out.clone(), out.join("maps")] {
        refused(
            &[
                "simulate",
                fig06.to_str().unwrap(),
                "--out",
                target.to_str().unwrap(),
            ],
            &["--out", "holds a sweep run"],
        );
    }
    assert_eq!(
        listing(&out),
        before,
        "a refused simulate wrote into the sweep"
    );
    // A corrupt run.json of a complete run: verified and rewritten by --resume.
    let good: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
    std::fs::write(out.join("run.json"), "{ truncated").unwrap();
    let o = sweep(&file, &out, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("run.json"), "{}", stderr(&o));
    let rj: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
    for k in [
        "plan_sha256",
        "input_sha256",
        "rows",
        "points",
        "schedule",
        "sweep",
        "pairs",
    ] {
        assert_eq!(rj[k], good[k], "{k}");
    }
    assert_eq!(rj["engines"], good["engines"]);
    assert!(rj["note"].as_str().unwrap().contains("rewritten"), "{rj}");
    // An intact run.json is left as it is.
    let text = std::fs::read(out.join("run.json")).unwrap();
    let o = sweep(&file, &out, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(out.join("run.json")).unwrap(), text);
    // sweeps/load_speed_map.toml: heavy loads reach the back flank, light loads only separate.
    let c = std::fs::read_to_string(repo("sweeps/load_speed_map.toml")).unwrap();
    let head: String = c.lines().take(5).collect::<Vec<_>>().join(" ");
    let heavy = head.find("heavy loads").unwrap();
    let light = head.find("light").unwrap();
    let back = head.find("back flank").unwrap();
    let sep = head.find("only separate").unwrap();
    assert!(heavy < back && back < light && light < sep, "{head}");
}

fn walk(p: &Path) -> Vec<String> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(p).unwrap() {
        let e = e.unwrap();
        let path = e.path();
        if path.is_dir() {
            v.extend(walk(&path));
        } else {
            v.push(path.display().to_string());
        }
    }
    v
}
