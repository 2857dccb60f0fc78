//! The 2D guarantee as an enumeration (the paper's Fig. 7 and 8 made exhaustive): every local
//! configuration a balanced quadtree produces around an element, cut by a straight line swept
//! over normals and offsets, meshed by the real stages.
//!
//! Only the refine stage is replaced (it builds the configuration instead of following a size
//! function); balance, adjust, minimize, extra minimizer and connect are the mesher's own
//! systems from [`crate::tri::pipeline`]. The line is one side of a large quadrilateral whose
//! other sides lie far outside the root box, so every cell sees a single straight piece: the
//! paper's planar-cut assumption, exactly.

use bevy_ecs::prelude::*;
use glam::{DVec2, DVec3};

use crate::check::{CheckOptions, check, triangle_angles};
use crate::components::{Minimizer, VertexId};
use crate::geometry::curve::{Curve, Sampling};
use crate::options::{Options, RegionSelection};
use crate::pipeline::Stage;
use crate::resources::{Domain, MeshOutput, RefineRequests, VertexCount};
use crate::systems::refine::refine_with;

/// The bound issue 8 asks of 2D: the paper's (19.47°, 141.06°) widened by its own 1.27°.
pub const BOUND: (f64, f64) = (18.2, 142.33);

/// Side of the root box, in units of the coarse cells.
const ROOT: f64 = 16.0;
/// Level of the coarse cells (side 1).
const BASE_LEVEL: u8 = 4;
/// The cut is the chord of a disc of this radius around the box centre; the arc closes it
/// far from the configuration.
const DISC: f64 = 6.0;
/// Only triangles within this distance of the box centre are recorded (the arc and the ends
/// of the chord are farther than two coarse cells from them).
const RECORDED: f64 = 3.0;

/// A local configuration: the level (relative to the coarse cells: -1, 0 or +1) each point
/// wants, as a function of its offset from the box centre, before a rotation by
/// `quarter_turns` x 90°.
#[derive(Clone, Copy, Debug)]
pub struct Configuration {
    pub name: &'static str,
    pub quarter_turns: u8,
    level: fn(DVec2) -> i8,
    /// Where the level changes meet, from the box centre (the sweep's lines pass near it).
    pub focus: DVec2,
}

impl Configuration {
    /// Level wanted at `p` (root-box coordinates, coarse cell = 1).
    fn level_at(&self, p: DVec2) -> u8 {
        let mut q = p - DVec2::splat(ROOT / 2.0);
        for _ in 0..self.quarter_turns {
            q = DVec2::new(q.y, -q.x);
        }
        (BASE_LEVEL as i8 + (self.level)(q)) as u8
    }

    /// The configuration's name with its orientation.
    pub fn label(&self) -> String {
        format!("{}, turned {}°", self.name, self.quarter_turns as u32 * 90)
    }
}

/// A configuration before turning: name, level field, focus, how many distinct quarter turns.
type Shape = (&'static str, fn(DVec2) -> i8, DVec2, u8);

/// Every configuration in every orientation: a uniform block; 2:1 changes across a side
/// (fine half), around a corner (one fine quadrant, three fine quadrants, a checkerboard of
/// quadrants touching only at a corner), a single fine cell among coarse ones and a single
/// coarse cell among fine ones, a coarse column between fine ones; and three levels in a row
/// (a cell with a coarser neighbour on one side and finer ones on the other), straight and
/// around a corner.
pub fn configurations() -> Vec<Configuration> {
    let shapes: [Shape; 10] = [
        ("uniform", |_| 0, DVec2::ZERO, 1),
        ("side", |q| i8::from(q.x < 0.0), DVec2::ZERO, 4),
        (
            "corner, one fine quadrant",
            |q| i8::from(q.x < 0.0 && q.y < 0.0),
            DVec2::ZERO,
            4,
        ),
        (
            "corner, three fine quadrants",
            |q| i8::from(q.x < 0.0 || q.y < 0.0),
            DVec2::ZERO,
            4,
        ),
        (
            "corner only (checkerboard)",
            |q| i8::from((q.x < 0.0) == (q.y < 0.0)),
            DVec2::ZERO,
            2,
        ),
        (
            "fine cell among coarse",
            |q| i8::from(in_unit_cell(q)),
            DVec2::splat(-0.5),
            1,
        ),
        (
            "coarse cell among fine",
            |q| i8::from(!in_unit_cell(q)),
            DVec2::splat(-0.5),
            1,
        ),
        (
            "coarse column between fine",
            |q| i8::from(!(-1.0..0.0).contains(&q.x)),
            DVec2::new(-0.5, 0.0),
            2,
        ),
        (
            "three levels in a row",
            |q| {
                if q.x < 0.0 { -1 } else { i8::from(q.x >= 1.0) }
            },
            DVec2::new(0.5, 0.0),
            4,
        ),
        (
            "three levels around a corner",
            |q| {
                if q.x < 0.0 && q.y < 0.0 {
                    -1
                } else {
                    i8::from(q.x >= 1.0 || q.y >= 1.0)
                }
            },
            DVec2::splat(0.5),
            4,
        ),
    ];
    shapes
        .iter()
        .flat_map(|&(name, level, focus, turns)| {
            (0..turns).map(move |t| {
                // The focus turns with the configuration (counter to the lookup's turn).
                let mut f = focus;
                for _ in 0..t {
                    f = DVec2::new(-f.y, f.x);
                }
                Configuration {
                    name,
                    quarter_turns: t,
                    level,
                    focus: f,
                }
            })
        })
        .collect()
}

/// The coarse cell [-1, 0]² next to the box centre.
fn in_unit_cell(q: DVec2) -> bool {
    (-1.0..0.0).contains(&q.x) && (-1.0..0.0).contains(&q.y)
}

/// A cutting line: unit normal at `normal_deg`, passing at signed distance `offset` from the
/// configuration's focus; the inside is the side the normal points away from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cut {
    pub normal_deg: f64,
    pub offset: f64,
}

/// The connect rule that made a triangle, read off its vertices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Rule {
    /// An inner edge coned to the centre minimizer of a cell with one side.
    InnerCentre,
    /// An inner edge coned to a minimizer on the curve.
    InnerBoundary,
    /// A sign-change edge's end with the minimizers of the two cells beside it.
    SignChange,
    /// An inner edge coned to an extra minimizer.
    ExtraFan,
    /// A filler (m, m', v) between a cell's minimizer and its extra minimizer.
    Filler,
    /// An edge with one end snapped, split on the diagonal of its two cells' minimizers.
    SnappedSplit,
    /// An inner edge coned to a cell's minimizer taken on a snapped point of its polygon
    /// (three grid points).
    InnerOnSnapped,
    /// An inner edge beside a boundary cell, split on the diagonal of its two cells'
    /// minimizers.
    InnerSplit,
}

impl Rule {
    pub const ALL: [Rule; 8] = [
        Rule::InnerCentre,
        Rule::InnerBoundary,
        Rule::SignChange,
        Rule::ExtraFan,
        Rule::Filler,
        Rule::SnappedSplit,
        Rule::InnerOnSnapped,
        Rule::InnerSplit,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Rule::InnerCentre => "inner edge, centre minimizer",
            Rule::InnerBoundary => "inner edge, boundary minimizer",
            Rule::SignChange => "sign-change edge",
            Rule::ExtraFan => "inner edge, extra minimizer",
            Rule::Filler => "filler (m, m', v)",
            Rule::SnappedSplit => "edge with one end snapped, split",
            Rule::InnerOnSnapped => "inner edge, minimizer on a snapped point",
            Rule::InnerSplit => "inner edge, split",
        }
    }
}

/// The worst triangle of one rule in one run (or over a sweep), with the cuts reaching it.
#[derive(Clone, Copy, Debug)]
pub struct Worst {
    pub min_deg: f64,
    pub min_cut: Cut,
    pub max_deg: f64,
    pub max_cut: Cut,
    pub triangles: usize,
}

impl Worst {
    fn new(cut: Cut) -> Worst {
        Worst {
            min_deg: 180.0,
            min_cut: cut,
            max_deg: 0.0,
            max_cut: cut,
            triangles: 0,
        }
    }

    fn merge(&mut self, other: &Worst) {
        if other.min_deg < self.min_deg {
            self.min_deg = other.min_deg;
            self.min_cut = other.min_cut;
        }
        if other.max_deg > self.max_deg {
            self.max_deg = other.max_deg;
            self.max_cut = other.max_cut;
        }
        self.triangles += other.triangles;
    }
}

/// What one cut of one configuration gave.
#[derive(Clone, Debug)]
pub struct CutOutcome {
    /// Worst triangle per rule that made any.
    pub rules: Vec<(Rule, Worst)>,
    /// The mesh's invariant problems (empty when valid) and whether a stage asked for a
    /// refinement (a repair round).
    pub problems: Vec<String>,
    pub needs_repair: bool,
}

/// The options the enumeration runs the stages with: the mesher's defaults, construction only.
pub fn construction_options() -> Options {
    Options {
        region: RegionSelection::Both,
        quality: false,
        threads: 1,
        ..Options::tri()
    }
}

/// The straight cut as a curve: the chord of a disc around the box centre along the line,
/// closed by the disc's arc on the inside (-normal) side.
fn line_curve(point: DVec2, normal: DVec2) -> Curve {
    let centre = DVec2::splat(ROOT / 2.0);
    let along = normal.perp();
    let d = (point - centre).dot(normal);
    let half = (DISC * DISC - d * d).sqrt();
    let foot = centre + normal * d;
    let (a, b) = (foot - along * half, foot + along * half);
    // From b round the arc (away from the normal) back to a.
    let (ta, tb) = ((a - centre).to_angle(), (b - centre).to_angle());
    let mut sweep = (ta - tb).rem_euclid(std::f64::consts::TAU);
    // The arc must pass on the -normal side.
    let mid = centre + DVec2::from_angle(tb + sweep * 0.5) * DISC;
    if (mid - foot).dot(normal) > 0.0 {
        sweep -= std::f64::consts::TAU;
    }
    let steps = 720;
    let mut ring = vec![a, b];
    for i in 1..steps {
        ring.push(centre + DVec2::from_angle(tb + sweep * i as f64 / steps as f64) * DISC);
    }
    let sampling = Sampling {
        max_turn_deg: 10.0,
        chord_error: 1e-3,
    };
    Curve::new(vec![ring], sampling).expect("a disc segment is a valid curve")
}

/// Meshes one configuration cut by one line with the real stages and records the worst
/// triangle of each rule in the configuration's interior.
pub fn run_cut(config: &Configuration, cut: Cut, options: &Options) -> CutOutcome {
    run_cut_with(config, cut, options, None)
}

/// [`run_cut`], also describing into `explain` the worst triangle of each rule: every vertex
/// with what it is (grid point: key, moved or snapped; minimizer: kind and cell).
pub fn run_cut_with(
    config: &Configuration,
    cut: Cut,
    options: &Options,
    explain: Option<&mut String>,
) -> CutOutcome {
    let normal = DVec2::from_angle(cut.normal_deg.to_radians());
    let centre = DVec2::splat(ROOT / 2.0);
    let curve = line_curve(centre + config.focus + normal * cut.offset, normal);
    let mut pipeline = crate::tri::pipeline(curve, options).expect("valid options");
    let domain = Domain {
        dim: 2,
        origin: DVec3::ZERO,
        root_size: ROOT,
    };
    pipeline.world_mut().insert_resource(domain);
    let config = *config;
    pipeline.set_stage(Stage::Refine, move |world: &mut World| {
        refine_with(world, |key, _| {
            let (lo, hi) = domain.cell_box(key);
            // The finest level of any configuration is BASE_LEVEL + 1: sample its cells.
            let n = 1usize << (BASE_LEVEL + 1).saturating_sub(key.level);
            let step = (hi - lo).truncate() / n as f64;
            let wanted = (0..n * n)
                .map(|i| {
                    let p = lo.truncate() + step * DVec2::new((i % n) as f64, (i / n) as f64);
                    config.level_at(p + step * 0.5)
                })
                .max()
                .unwrap_or(BASE_LEVEL);
            key.level < wanted
        });
    });
    pipeline.run().expect("the stages run on a configuration");
    let world = pipeline.world_mut();
    let near = |p: DVec3| (p.truncate() - centre).length() <= RECORDED;
    let needs_repair = world
        .resource::<RefineRequests>()
        .0
        .iter()
        .any(|&k| near(domain.cell_center(k)));
    let grid_points = world
        .query::<&crate::components::GridPoint>()
        .iter(world)
        .count() as u32;
    let mut kinds = vec![None; world.resource::<VertexCount>().0 as usize];
    let mut minimizers = world.query::<(&VertexId, &Minimizer)>();
    for (id, m) in minimizers.iter(world) {
        kinds[id.0 as usize] = Some(*m);
    }
    let mesh = &world.resource::<MeshOutput<3>>().0;
    let grid = world.resource::<crate::systems::adjust::GridTable>();
    let cells = &world
        .resource::<crate::systems::minimize::quadtree::QuadCells>()
        .cells;
    let polygon_of = |e: Entity| {
        cells
            .iter()
            .find(|c| c.entity == e)
            .map(|c| &c.polygon[..c.len as usize])
    };
    // A triangle (v, m, m') of two cells' minimizers: the split of an edge with one end
    // snapped when v or the edge's other end (a neighbour of v in both polygons) is snapped,
    // of an inner edge when that end is on v's side, else a sign-change edge's.
    let split_rule = |element: [u32; 3], grid_points: u32, a: &Minimizer, b: &Minimizer| {
        let Some(&v) = element.iter().find(|&&v| v < grid_points) else {
            return Rule::SignChange;
        };
        let (Some(p), Some(q)) = (polygon_of(a.cell), polygon_of(b.cell)) else {
            return Rule::SignChange;
        };
        let around = |p: &[u32]| -> Vec<u32> {
            let n = p.len();
            p.iter()
                .position(|&s| s == v)
                .map_or(Vec::new(), |i| vec![p[(i + 1) % n], p[(i + n - 1) % n]])
        };
        let shared: Vec<u32> = around(p)
            .into_iter()
            .filter(|u| around(q).contains(u))
            .collect();
        let sign = |s: u32| grid.samples[s as usize].sign;
        if sign(v).is_zero() || shared.iter().any(|&u| sign(u).is_zero()) {
            Rule::SnappedSplit
        } else if shared.iter().any(|&u| sign(u) == sign(v)) {
            Rule::InnerSplit
        } else {
            Rule::SignChange
        }
    };
    let boundary = world.resource::<crate::resources::CurveInput>().0.clone();
    let distance = move |p: DVec3| boundary.distance3(p);
    let (lo, hi) = domain.bounds();
    let report = check(mesh, &CheckOptions::with_domain(lo, hi), Some(&distance));
    let mut rules: Vec<(Rule, Worst)> = Vec::new();
    let mut worst_elements: Vec<(Rule, f64, [u32; 3])> = Vec::new();
    for element in &mesh.elements {
        let points = element.map(|v| mesh.vertices[v as usize]);
        if !points.iter().all(|&p| near(p)) {
            continue;
        }
        let apexes: Vec<Minimizer> = element
            .iter()
            .filter(|&&v| v >= grid_points)
            .filter_map(|&v| kinds[v as usize])
            .collect();
        let rule = match apexes.as_slice() {
            [] => Rule::InnerOnSnapped,
            [m] if m.extra => Rule::ExtraFan,
            [m] if m.on_boundary => Rule::InnerBoundary,
            [_] => Rule::InnerCentre,
            [a, b] if a.cell == b.cell => Rule::Filler,
            [a, b] => split_rule(*element, grid_points, a, b),
            _ => Rule::SignChange,
        };
        let angles = triangle_angles(points[0], points[1], points[2]);
        let mut worst = Worst::new(cut);
        worst.min_deg = angles.iter().copied().fold(180.0, f64::min);
        worst.max_deg = angles.iter().copied().fold(0.0, f64::max);
        if crate::check::signed_measure(points) <= 0.0 {
            worst.min_deg = 0.0;
            worst.max_deg = 180.0;
        }
        worst.triangles = 1;
        let badness =
            (worst.min_deg - crate::TRI_MIN_ANGLE).min(crate::TRI_MAX_ANGLE - worst.max_deg);
        match worst_elements.iter_mut().find(|(r, _, _)| *r == rule) {
            Some(w) if w.1 <= badness => {}
            Some(w) => *w = (rule, badness, *element),
            None => worst_elements.push((rule, badness, *element)),
        }
        match rules.iter_mut().find(|(r, _)| *r == rule) {
            Some((_, w)) => w.merge(&worst),
            None => rules.push((rule, worst)),
        }
    }
    if let Some(out) = explain {
        let grid = world.resource::<crate::systems::adjust::GridTable>();
        for (rule, badness, element) in &worst_elements {
            out.push_str(&format!("{}: margin {badness:.2}°\n", rule.name()));
            let points = element.map(|v| mesh.vertices[v as usize]);
            let angles = triangle_angles(points[0], points[1], points[2]);
            for (k, &v) in element.iter().enumerate() {
                let p = points[k];
                let what = if v < grid_points {
                    let s = &grid.samples[v as usize];
                    let home = domain.position(s.key);
                    format!(
                        "grid {:?} {:?}, moved {:.4}",
                        s.key.coords().map(|c| c as f64 * domain.unit()),
                        s.sign,
                        (p - home).length()
                    )
                } else {
                    let m = kinds[v as usize].expect("a minimizer");
                    let key = world.get::<crate::components::Cell>(m.cell).map(|c| c.key);
                    let (home, size) = key.map_or((DVec3::ZERO, 0.0), |k| {
                        (domain.cell_center(k), domain.cell_size(k))
                    });
                    format!(
                        "minimizer extra={} boundary={} cell centre ({:.3}, {:.3}) size {size}, from centre {:.4}",
                        m.extra,
                        m.on_boundary,
                        home.x,
                        home.y,
                        (p - home).length()
                    )
                };
                out.push_str(&format!(
                    "  ({:.4}, {:.4}) angle {:.2}°, line distance {:+.4}: {what}\n",
                    p.x,
                    p.y,
                    angles[k],
                    (p.truncate() - (centre + config.focus + normal * cut.offset)).dot(normal)
                ));
            }
        }
    }
    CutOutcome {
        rules,
        problems: report.problems(),
        needs_repair,
    }
}

/// The worst case of every (configuration, rule) over a sweep, and the runs that failed.
#[derive(Clone, Debug, Default)]
pub struct Table {
    pub rows: Vec<(String, Rule, Worst)>,
    /// (configuration, cut, what went wrong) of every invalid mesh or repair request.
    pub failures: Vec<(String, Cut, String)>,
    /// (configuration, cut, rule, min, max) of every cut whose worst triangle of a rule
    /// leaves [`BOUND`].
    pub outside: Vec<(String, Cut, Rule, f64, f64)>,
    pub cuts: usize,
}

impl Table {
    /// The worst minimum and maximum angle over every row.
    pub fn range(&self) -> (f64, f64) {
        self.rows.iter().fold((180.0, 0.0), |(lo, hi), (_, _, w)| {
            (lo.min(w.min_deg), hi.max(w.max_deg))
        })
    }

    /// The table in Markdown: configuration, rule, worst min and max with their cuts.
    pub fn markdown(&self) -> String {
        let mut out = String::from(
            "| configuration | rule | triangles | worst min | cut (normal°, offset) | worst max | cut (normal°, offset) |\n|---|---|---|---|---|---|---|\n",
        );
        for (config, rule, w) in &self.rows {
            out += &format!(
                "| {config} | {} | {} | {:.2}° | ({:.4}, {:+.4}) | {:.2}° | ({:.4}, {:+.4}) |\n",
                rule.name(),
                w.triangles,
                w.min_deg,
                w.min_cut.normal_deg,
                w.min_cut.offset,
                w.max_deg,
                w.max_cut.normal_deg,
                w.max_cut.offset
            );
        }
        out
    }
}

/// Runs the cuts on plain threads with large stacks, one pipeline at a time per thread
/// (rayon workers nesting the pipelines' own pools overflowed their stacks on long sweeps).
fn run_cuts(config: &Configuration, cuts: &[Cut], options: &Options) -> Vec<(Cut, CutOutcome)> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut outcomes: Vec<Option<(Cut, CutOutcome)>> = vec![None; cuts.len()];
    std::thread::scope(|scope| {
        let chunk = cuts.len().div_ceil(threads).max(1);
        for (slots, part) in outcomes.chunks_mut(chunk).zip(cuts.chunks(chunk)) {
            std::thread::Builder::new()
                .stack_size(64 << 20)
                .spawn_scoped(scope, move || {
                    for (slot, &cut) in slots.iter_mut().zip(part) {
                        *slot = Some((cut, run_cut(config, cut, options)));
                    }
                })
                .expect("a sweep thread starts");
        }
    });
    outcomes.into_iter().flatten().collect()
}

/// Sweeps `normals` directions over the full turn and `offsets` line positions across
/// [-1, 1] coarse cells around each configuration's focus, in parallel over cuts.
pub fn sweep(configs: &[Configuration], normals: usize, offsets: usize) -> Table {
    let options = construction_options();
    let mut table = Table::default();
    for config in configs {
        let cuts: Vec<Cut> = (0..normals)
            .flat_map(|i| {
                (0..offsets).map(move |j| Cut {
                    // Irrational-ish starts keep the lines off exact grid symmetries.
                    normal_deg: (i as f64 + 0.37) * 360.0 / normals as f64,
                    // Off the dyadic fractions, where adjust's thresholds tie exactly.
                    offset: -1.0 + 2.0 * (j as f64 + 0.5) / offsets as f64 + 0.0123,
                })
            })
            .collect();
        let outcomes = run_cuts(config, &cuts, &options);
        let mut worst: Vec<(Rule, Worst)> = Vec::new();
        for (cut, outcome) in outcomes {
            table.cuts += 1;
            if !outcome.problems.is_empty() || outcome.needs_repair {
                let mut what = outcome.problems.join("; ");
                if outcome.needs_repair {
                    what += " (asked for refinement)";
                }
                table.failures.push((config.label(), cut, what));
            }
            for (rule, w) in outcome.rules {
                if w.min_deg <= BOUND.0 || w.max_deg >= BOUND.1 {
                    table
                        .outside
                        .push((config.label(), cut, rule, w.min_deg, w.max_deg));
                }
                match worst.iter_mut().find(|(r, _)| *r == rule) {
                    Some((_, acc)) => acc.merge(&w),
                    None => worst.push((rule, w)),
                }
            }
        }
        worst.sort_by_key(|(r, _)| *r);
        table
            .rows
            .extend(worst.into_iter().map(|(r, w)| (config.label(), r, w)));
    }
    table
}
