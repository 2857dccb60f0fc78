//! The quick 3D enumeration (issue 8): local configurations of a strongly balanced octree,
//! meshed by the real stages, against the bounds `docs/guarantee-3d.md` states (the dense
//! sweep there is `cargo run --release --example enumerate3d`).

use dcmesh::Options;
use dcmesh::enumerate3d::{Configuration, Outcome, Rule, quick_cuts, sweep};

fn options() -> Options {
    Options {
        threads: 1,
        ..Options::tet()
    }
}

fn total(classes: &[(Configuration, Outcome)]) -> Outcome {
    let mut total = Outcome::default();
    for (_, o) in classes {
        total.merge(o);
    }
    total
}

/// Without a surface every mask (every orientation of every level change across a face, an
/// edge and a corner) is valid and inside the table's grid bound (30°, 114.09°): no tet of the
/// 135° level-change class is left (before the face split: 30°-135°).
#[test]
fn level_changes_without_a_surface_stay_inside_the_grid_bound() {
    let all: Vec<Configuration> = (0..=255u8).map(Configuration).collect();
    let classes = sweep(&all, &[None], &options()).unwrap();
    assert_eq!(classes.len(), 22);
    let t = total(&classes);
    assert!(
        t.problems.is_empty(),
        "{:?}",
        &t.problems[..3.min(t.problems.len())]
    );
    let (lo, hi) = t.range();
    assert!(
        lo >= 30.0 - 1e-6 && hi <= 114.09 + 0.01,
        "range ({lo}, {hi})"
    );
    assert!(
        t.rules.contains_key(&Rule::FaceSplit),
        "no level-change face was split"
    );
    assert!(
        !t.rules.contains_key(&Rule::Ring3),
        "a three-cell ring kept its 135° tets"
    );
}

/// Planar cuts over every configuration class: faces always match (each shared by two tets of
/// opposite orientation, the regions meeting only on the plane), and the rules the table
/// bounds stay inside their bounds. Inverted tets remain possible only where the table says
/// so (inner edges near the surface and surface edges whose faces are not split).
#[test]
fn planar_cuts_keep_faces_matched_and_rules_bounded() {
    let cuts = quick_cuts();
    let classes = sweep(&Configuration::classes(), &cuts, &options()).unwrap();
    let t = total(&classes);
    let mismatched: Vec<&String> = t
        .problems
        .iter()
        .filter(|p| !p.ends_with("is not positive"))
        .collect();
    assert!(
        mismatched.is_empty(),
        "{:?}",
        &mismatched[..3.min(mismatched.len())]
    );
    for (rule, worst) in &t.rules {
        let may_invert = matches!(
            rule,
            Rule::Ring4NearSurface | Rule::Ring3NearSurface | Rule::SurfaceEdge
        );
        assert!(
            may_invert || worst.inverted == 0,
            "{}: {} inverted",
            rule.name(),
            worst.inverted
        );
    }
    // The sign-change pyramids and tets, the paper's own rule (Fig. 12c-e), the cones from
    // extra minimizers and their fillers: the table's figures.
    let bound = |rule: Rule, lo: f64, hi: f64| {
        if let Some(w) = t.rules.get(&rule) {
            assert!(
                w.min >= lo && w.max <= hi,
                "{}: ({}, {}) outside ({lo}, {hi}) at {:?} / {:?}",
                rule.name(),
                w.min,
                w.max,
                w.min_cut,
                w.max_cut
            );
        }
    };
    bound(Rule::ExtraCone, EXTRA_CONE.0, EXTRA_CONE.1);
    bound(Rule::Filler, FILLER.0, FILLER.1);
    bound(Rule::SignChangePyramid, SIGN_CHANGE.0, SIGN_CHANGE.1);
    bound(Rule::SignChangeTet, SIGN_CHANGE.0, SIGN_CHANGE.1);
    bound(Rule::Ring4, 45.0 - 1e-6, 90.0 + 1e-6);
}

/// The sign-change bound of docs/guarantee-3d.md.
const SIGN_CHANGE: (f64, f64) = (13.46 - 0.01, 156.14 + 0.01);

/// The extra-minimizer bounds of docs/guarantee-3d.md (cones, fillers), since the stage scores
/// m with connect's face split (fillers before: 1.94°-172.81°).
const EXTRA_CONE: (f64, f64) = (32.91 - 0.01, 128.42 + 0.01);
const FILLER: (f64, f64) = (9.96 - 0.01, 139.88 + 0.01);
