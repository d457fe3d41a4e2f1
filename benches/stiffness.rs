//! Time of one analytical mesh-stiffness cycle table (GP1, 1024 samples), the work behind
//! `gearsweep stiffness` and every `[stiffness] model = "analytical"` case.

use criterion::{criterion_group, criterion_main, Criterion};
use gearsweep::geometry::{MaterialSpec, PairGeometry, PairSpec};
use gearsweep::stiffness::analytical_table;
use std::hint::black_box;

fn gp1() -> PairSpec {
    PairSpec {
        teeth: [18, 29],
        module_mm: 3.0,
        profile_shift: [0.8, -0.66],
        pressure_angle_deg: 20.0,
        face_width_mm: 12.0,
        helix_angle_deg: 0.0,
        center_distance_mm: None,
        addendum_coeff: 1.0,
        dedendum_coeff: 1.25,
        tool_tip_radius_coeff: 0.38,
        bore_diameter_mm: None,
    }
}

fn bench(c: &mut Criterion) {
    let mat = MaterialSpec::default();
    let spec = gp1();
    c.bench_function(
        "analytical_table GP1 1024 samples (geometry + table)",
        |b| {
            b.iter(|| {
                let g = PairGeometry::new(black_box(&spec)).unwrap();
                analytical_table(&g, &mat, black_box(1024)).unwrap()
            })
        },
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
