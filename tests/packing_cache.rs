//! Set-up reuse: a run through a caller's `PackingCache` gives the same result JSON, field for
//! field, as the same run packed from scratch (`engine::run`), for two specs that share a
//! packing (the calibrated and shared-node variants of one crack layout and seed: adhesion is not
//! an input of the packing) and one that must not share it (offset cracks move the bumpy glass
//! obstacles the PVB packs against). The cache must also count what it built and reused, so the
//! benches' "packings built" figure is true.

use fraglam::engine::{run, run_with, PackingCache, RunResult, Silent};
use fraglam::input::parse_spec;
use rayon::prelude::*;
use serde_json::{json, Value};

/// The result JSON without the wall-clock fields (the only ones that may differ).
fn text(mut r: RunResult) -> String {
    r.diagnostics.wall_time_s = 0.0;
    r.diagnostics.setup_time_s = 0.0;
    serde_json::to_string(&r).unwrap()
}

fn specs() -> [Value; 3] {
    let base = json!({"test": "mtct", "resolution": "coarse", "n50": 20, "displacement_mm": 0.8, "snapshots": 1, "seed": 7});
    let mut shared = base.clone();
    shared["adhesion"] = json!("shared_nodes");
    let mut offset = base.clone();
    offset["cracks"] = json!("offset");
    [base, shared, offset]
}

#[test]
fn cached_packings_give_the_same_result_json() {
    let plans: Vec<_> = specs().iter().map(|s| parse_spec(s).unwrap()).collect();
    let fresh: Vec<String> = plans
        .par_iter()
        .map(|p| text(run(p, &mut Silent).unwrap()))
        .collect();
    let cache = PackingCache::new(8);
    let cached: Vec<String> = plans
        .iter()
        .map(|p| text(run_with(p, &mut Silent, &cache).unwrap()))
        .collect();
    for (k, (a, b)) in fresh.iter().zip(&cached).enumerate() {
        assert_eq!(a, b, "spec {k}: the cached run differs from the fresh one");
    }
    // calibrated and shared nodes share one packing; offset cracks need their own
    assert_eq!((cache.built(), cache.reused()), (2, 1));
    // and the three results are not trivially equal to one another
    assert_ne!(cached[0], cached[1]);
    assert_ne!(cached[0], cached[2]);
    // a repeat through the warm cache, from two threads at once, is still the same
    let again: Vec<String> = plans
        .par_iter()
        .map(|p| text(run_with(p, &mut Silent, &cache).unwrap()))
        .collect();
    assert_eq!(again, fresh);
    assert_eq!((cache.built(), cache.reused()), (2, 4));
}

#[test]
fn a_different_seed_or_interlayer_is_a_different_packing() {
    let cache = PackingCache::new(8);
    let mut s = specs()[0].clone();
    s["displacement_mm"] = json!(0.05);
    let a = text(run_with(&parse_spec(&s).unwrap(), &mut Silent, &cache).unwrap());
    s["seed"] = json!(8);
    let b = text(run_with(&parse_spec(&s).unwrap(), &mut Silent, &cache).unwrap());
    s["seed"] = json!(7);
    s["interlayer_mm"] = json!(1.2);
    let c_plan = parse_spec(&s).unwrap();
    let c = text(run_with(&c_plan, &mut Silent, &cache).unwrap());
    assert_eq!((cache.built(), cache.reused()), (3, 0));
    assert_ne!(a, b);
    assert_ne!(a, c);
    assert_eq!(c, text(run(&c_plan, &mut Silent).unwrap()));
}
