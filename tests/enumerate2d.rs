//! Issue 8, 2D: a quick sweep of the enumeration (`dcmesh::enumerate2d`): every quadtree
//! configuration in every orientation, cut by straight lines over a coarse set of normals and
//! offsets, meshed by the real stages. The dense sweep is `examples/enumerate2d.rs`, whose
//! table is `docs/guarantee-2d.md`.

use dcmesh::enumerate2d::{Rule, configurations, sweep};

/// The paper's range widened by its own measured 1.27° (issue 8).
const MIN_DEG: f64 = 18.2;
const MAX_DEG: f64 = 142.33;

/// Every mesh of the sweep is valid and no stage asks for a refinement near the cut.
#[test]
fn quick_sweep_is_valid() {
    let configs = configurations();
    let table = sweep(&configs, 12, 3);
    assert_eq!(table.cuts, configs.len() * 12 * 3);
    // Every configuration made triangles of the rules every cut has.
    for config in &configs {
        for rule in [Rule::InnerCentre, Rule::InnerBoundary, Rule::SignChange] {
            assert!(
                table
                    .rows
                    .iter()
                    .any(|(c, r, w)| *c == config.label() && *r == rule && w.triangles > 0),
                "{}: no {} triangle recorded",
                config.label(),
                rule.name()
            );
        }
    }
    let failures: Vec<String> = table
        .failures
        .iter()
        .map(|(c, cut, what)| format!("{c} {cut:?}: {what}"))
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    let (lo, hi) = table.range();
    println!(
        "quick sweep: {} cuts, worst [{lo:.2}°, {hi:.2}°]",
        table.cuts
    );
}

/// The bound of issue 8 on every configuration and rule of the quick sweep. The dense sweep
/// still breaks it at 2:1 changes, by at most 0.62° (17.81° / 142.95°,
/// `docs/guarantee-2d.md`), so this is a guard against regressions, not the proof.
#[test]
fn quick_sweep_stays_in_range() {
    let table = sweep(&configurations(), 12, 3);
    let misses: Vec<String> = table
        .rows
        .iter()
        .filter(|(_, _, w)| w.min_deg <= MIN_DEG || w.max_deg >= MAX_DEG)
        .map(|(c, r, w)| {
            format!(
                "{c}, {}: [{:.2}°, {:.2}°] at {:?} / {:?}",
                r.name(),
                w.min_deg,
                w.max_deg,
                w.min_cut,
                w.max_cut
            )
        })
        .collect();
    assert!(misses.is_empty(), "{}", misses.join("\n"));
}
