//! Determinism: the same spec and seed give bit-identical results whatever the rayon thread count
//! (runs are independent and the engine has no hidden shared state), and a different seed gives a
//! different packing.

use fraglam::engine::{run, Silent};
use fraglam::spec::parse_spec;
use rayon::prelude::*;
use serde_json::json;

fn sweep(threads: usize) -> Vec<String> {
    let specs = [
        json!({"test": "mtct", "resolution": "coarse", "n50": 10, "displacement_mm": 0.6, "snapshots": 0}),
        json!({"test": "mtct", "resolution": "coarse", "n50": 45, "cracks": "offset", "displacement_mm": 0.6, "snapshots": 0}),
        json!({"test": "mtct", "resolution": "coarse", "n50": 80, "adhesion": "shared_nodes", "displacement_mm": 0.6, "snapshots": 0}),
    ];
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        specs
            .par_iter()
            .map(|s| {
                let r = run(&parse_spec(s).unwrap(), &mut Silent).unwrap();
                serde_json::to_string(&(&r.curve, &r.metrics, &r.broken_bonds)).unwrap()
            })
            .collect()
    })
}

#[test]
fn bit_identical_with_one_and_two_threads() {
    assert_eq!(sweep(1), sweep(2));
}

#[test]
fn the_seed_changes_the_packing() {
    let a = run(
        &parse_spec(
            &json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 0.3, "seed": 1}),
        )
        .unwrap(),
        &mut Silent,
    )
    .unwrap();
    let b = run(
        &parse_spec(
            &json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 0.3, "seed": 2}),
        )
        .unwrap(),
        &mut Silent,
    )
    .unwrap();
    assert_ne!(a.curve.force_n, b.curve.force_n);
}
