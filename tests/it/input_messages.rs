//! Input messages (issue 21's last items): values that serde used to reject with "did not match
//! any variant of untagged enum" or "invalid type: unit variant", the pointed tooth blamed on the
//! input that points it, `--set` blamed in `modes`, damping ratios of elements a drive does not
//! have, `speed_axis` on a non-speed x, the note when more Poincaré samples are asked than the
//! record window holds, and a diverged case (exit 3) naming the input to change.

use super::common::{gearsweep, repo};
use std::path::Path;
use std::process::Output;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit `code` with every `want` in stderr and none of `never`; returns stderr.
fn exits(o: &Output, code: i32, want: &[&str]) -> String {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(code), "want exit {code}: {e}");
    for w in want {
        assert!(e.contains(w), "want {w:?} in: {e}");
    }
    for never in ["untagged enum", "unit variant", "panicked"] {
        assert!(!e.contains(never), "{never:?} in: {e}");
    }
    e
}

/// GP1 at Ω = 0.8 with `extra` appended, written to `dir/case.toml`.
fn gp1_case(dir: &Path, extra: &str) -> String {
    let base = std::fs::read_to_string(repo("sweeps/pairs/gp1.toml")).unwrap();
    let p = dir.join("case.toml");
    std::fs::write(
        &p,
        format!("{base}\n[operating]\nspeed_ratio = 0.8\nload_n_per_mm = 100\n{extra}"),
    )
    .unwrap();
    p.to_str().unwrap().to_owned()
}

fn simulate(dir: &Path, extra: &str) -> Output {
    gearsweep(&["simulate", &gp1_case(dir, extra), "--json"])
}

#[test]
fn per_gear_values_say_what_was_expected() {
    let d = tempfile::tempdir().unwrap();
    let cases = [
        (
            "[modification]\ntip_relief_um = 10\ntip_relief_length_mm = \"medium\"\n",
            &[
                "modification.tip_relief_length_mm",
                "\"medium\"",
                "\"long\" or \"short\"",
            ][..],
        ),
        (
            "[modification]\ntip_relief_um = [1, 2, 3]\n",
            &[
                "modification.tip_relief_um",
                "a list of 3 values",
                "[pinion, wheel]",
            ][..],
        ),
        (
            "[modification]\ntip_relief_um = \"x\"\n",
            &["modification.tip_relief_um", "not a number"][..],
        ),
        (
            "[modification]\ntip_relief_um = 10\nrelief_shape = 2\n",
            &["modification.relief_shape", "\"linear\" or \"parabolic\""][..],
        ),
        (
            "[modification]\ntip_relief_um = 10\nrelief_shape = \"cubic\"\n",
            &["modification.relief_shape", "\"cubic\""][..],
        ),
    ];
    for (extra, want) in cases {
        exits(&simulate(d.path(), extra), 2, want);
    }
    // The accepted forms still parse: one value, a pair, a named length beside a number.
    let ok = simulate(
        d.path(),
        "[modification]\ntip_relief_um = [10, 6]\ntip_relief_length_mm = [\"long\", 1.5]\nrelief_shape = \"parabolic\"\n",
    );
    assert!(ok.status.success(), "{}", stderr(&ok));
}

#[test]
fn a_pointed_tooth_is_blamed_on_the_input_that_points_it() {
    let d = tempfile::tempdir().unwrap();
    let f = gp1_case(d.path(), "");
    // GP1's pinion (x = 0.8) keeps a tip at h_a* = 1; h_a* = 1.6 points it.
    let e = exits(
        &gearsweep(&["stiffness", &f, "--set", "pair.addendum_coeff=1.6"]),
        2,
        &["pair.addendum_coeff", "pointed tooth"],
    );
    assert!(!e.contains("`pair.profile_shift[0]`"), "{e}");
    // A shift that points the tooth at the standard addendum is blamed on the shift.
    exits(
        &gearsweep(&["stiffness", &f, "--set", "pair.profile_shift=[1.6, -0.66]"]),
        2,
        &["pair.profile_shift[0]", "pointed tooth"],
    );
}

#[test]
fn stiffness_needs_a_load_above_zero_and_an_existing_file() {
    let gp1 = repo("sweeps/pairs/gp1.toml");
    exits(
        &gearsweep(&["stiffness", gp1.to_str().unwrap(), "--load", "0"]),
        2,
        &["--load", "> 0"],
    );
    exits(
        &gearsweep(&["stiffness", "/nonexistent/case.toml"]),
        2,
        &["FILE", "/nonexistent/case.toml", "no such file"],
    );
}

#[test]
fn modes_blames_the_set_that_breaks_the_file() {
    let f = repo("sweeps/system_gp1_4419hz.toml");
    exits(
        &gearsweep(&["modes", f.to_str().unwrap(), "--set", "system.bogus=1"]),
        2,
        &["--set", "system.bogus=1", "system.bogus = 1: unknown key"],
    );
}

#[test]
fn damping_of_an_element_the_drive_lacks_is_refused() {
    let d = tempfile::tempdir().unwrap();
    for (extra, key) in [
        (
            "[system]\ninput_shaft_damping_ratio = 0.05\n",
            "system.input_shaft_damping_ratio",
        ),
        (
            "[system]\nmotor_inertia_kg_m2 = 0.01\noutput_shaft_damping_ratio = 0.05\n",
            "system.output_shaft_damping_ratio",
        ),
        (
            "[system]\nbearing_damping_ratio = 0.05\n",
            "system.bearing_damping_ratio",
        ),
    ] {
        exits(&simulate(d.path(), extra), 2, &[key, "does not have"]);
    }
    // With its shaft the same ratio is accepted.
    let ok = simulate(
        d.path(),
        "[system]\nmotor_inertia_kg_m2 = 0.02\ninput_shaft_stiffness_nm_per_rad = 3e5\ninput_shaft_damping_ratio = 0.05\n",
    );
    assert!(ok.status.success(), "{}", stderr(&ok));
}

#[test]
fn speed_axis_on_a_non_speed_x_is_refused_before_integrating() {
    let d = tempfile::tempdir().unwrap();
    let small = std::fs::read_to_string(repo("tests/fixtures/sweep/small.toml")).unwrap();
    let f = d.path().join("s.toml");
    std::fs::write(
        &f,
        format!("{small}\n[[output.curve]]\nx = \"backlash_um\"\nmetric = \"dte_pp_um\"\nspeed_axis = \"rpm\"\nwhere = {{ load_n_per_mm = 10, speed_ratio = 0.5 }}\n"),
    )
    .unwrap();
    let out = d.path().join("run");
    exits(
        &gearsweep(&[
            "sweep",
            f.to_str().unwrap(),
            "--backend",
            "cpu",
            "--out",
            out.to_str().unwrap(),
        ]),
        2,
        &["output.curve[0].speed_axis", "backlash_um"],
    );
    assert!(!out.exists(), "a refused sweep left {}", out.display());
}

#[test]
fn more_poincare_samples_than_recorded_cycles_get_a_note() {
    let d = tempfile::tempdir().unwrap();
    let o = simulate(
        d.path(),
        "[integration]\nrecord_mesh_cycles = 20\ntransient_mesh_cycles = 20\npoincare_samples = 64\n",
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("poincare_samples = 64") && e.contains("holds 21"),
        "{e}"
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["poincare_um"].as_array().unwrap().len(), 21);
}

#[test]
fn a_diverged_case_names_the_input_to_change() {
    let d = tempfile::tempdir().unwrap();
    // The fewest steps allowed (4 per mesh period) at Ω = 0.3: ω_n·Δt = 2π/(0.3·4) ≈ 5.24, above
    // RK4's limit 2√2; the message must say so and how many steps are needed (⌈64/0.3⌉ = 214).
    let f = gp1_case(d.path(), "[integration]\nsteps_per_mesh = 4\n");
    let o = gearsweep(&[
        "simulate",
        &f,
        "--json",
        "--set",
        "operating.speed_ratio=0.3",
    ]);
    let e = exits(
        &o,
        3,
        &["diverged", "integration.steps_per_mesh = 4", "at least 214"],
    );
    assert!(e.contains("ω·Δt = 5.236"), "{e}");
}
