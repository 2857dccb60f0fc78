//! The enumeration behind the 3D angle guarantee (issue 8; the paper's Figs. 7 and 12): every
//! local configuration a strongly balanced octree has around an element, cut by planes, meshed
//! by the real stages (balance, adjust, minimize, extra minimizer, connect) over a [`Plane`],
//! and the worst tet recorded per connect rule.
//!
//! A configuration is a 2x2x2 block of level-3 cells at the centre of the root [0, 1]^3 of
//! which any subset is split once more: around the block's centre vertex that gives every ring of one or two
//! levels a finest edge can have (4 cells of one level, 4 of two levels, 3 where the edge lies
//! inside a coarser face) in every orientation, and level changes across faces, edges and
//! corners. Only tets whose grid points all lie in the block count. The block sits in a shell of
//! level-3 cells, so every cell those tets touch is two cells away from the root box, where a
//! plane leaves the domain and grid points do not move.

use std::collections::HashMap;
use std::sync::Arc;

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::check::{dihedral_angles, signed_measure};
use crate::components::keys::ROOT_UNITS;
use crate::components::{CellKey, GridPoint, Minimizer, Position, Sign, VertexId};
use crate::error::Result;
use crate::geometry::Boundary;
use crate::geometry::plane::Plane;
use crate::mesh::TetMesh;
use crate::options::Options;
use crate::resources::{CellIndex, Domain, MeshOutput};
use crate::systems::refine::{ensure_root, split_leaves};

/// Level of the block's cells.
pub const BLOCK_LEVEL: u8 = 3;

/// What made a tet: the connect rule, split where the paper's bounds differ.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Rule {
    /// Inner edge with four cells around it, cell-centre minimizers, unmoved ends.
    Ring4,
    /// Inner edge inside a coarser cell's face (three cells), centres, unmoved ends.
    Ring3,
    /// Inner edge of four cells with a minimizer on the surface or a moved (pushed or snapped)
    /// end.
    Ring4NearSurface,
    /// The same around an edge of three cells.
    Ring3NearSurface,
    /// Inner edge with both ends snapped onto the surface.
    SurfaceEdge,
    /// Sign-change edge of four cells: the pyramid from an end, split on a diagonal.
    SignChangePyramid,
    /// Sign-change edge of three cells: one tet from each end.
    SignChangeTet,
    /// Pyramids over the ring of a removed edge (`systems/connect/edge_removal.rs`): one grid
    /// point and three minimizers whose two ends are not a sign change.
    EdgeRemoval,
    /// Cones over a face split through a point on the surface.
    FaceSplit,
    /// A face triangulated by its own corners, each triangle coned to both cells' minimizers.
    FaceTriangulated,
    /// Cones from an extra minimizer.
    ExtraCone,
    /// Filler tets (m, m', e) between a cell's two minimizers.
    Filler,
    /// Anything else (a bug in the classification).
    Other,
}

impl Rule {
    /// Every rule, in table order.
    pub const ALL: [Rule; 13] = [
        Rule::Ring4,
        Rule::Ring3,
        Rule::Ring4NearSurface,
        Rule::Ring3NearSurface,
        Rule::SurfaceEdge,
        Rule::SignChangePyramid,
        Rule::SignChangeTet,
        Rule::EdgeRemoval,
        Rule::FaceSplit,
        Rule::FaceTriangulated,
        Rule::ExtraCone,
        Rule::Filler,
        Rule::Other,
    ];

    /// The name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Rule::Ring4 => "inner edge, 4 cells",
            Rule::Ring3 => "inner edge, 3 cells (level change)",
            Rule::Ring4NearSurface => "inner edge, 4 cells, near surface",
            Rule::Ring3NearSurface => "inner edge, 3 cells, near surface",
            Rule::SurfaceEdge => "surface edge (both ends snapped)",
            Rule::SignChangePyramid => "sign-change pyramid (4 cells)",
            Rule::SignChangeTet => "sign-change tet (3 cells)",
            Rule::EdgeRemoval => "edge removed (pyramids over its ring)",
            Rule::FaceSplit => "face split",
            Rule::FaceTriangulated => "face triangulated",
            Rule::ExtraCone => "extra-minimizer cone",
            Rule::Filler => "filler (m, m', e)",
            Rule::Other => "other",
        }
    }
}

/// A local configuration: bit i set when block cell i (bit 0 = x, 1 = y, 2 = z of its place in
/// the block) is split.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Configuration(pub u8);

impl Configuration {
    /// The smallest mask among the 48 rotations and reflections of the block.
    pub fn canonical(self) -> Configuration {
        let mut best = self.0;
        let permutations = (0..27usize)
            .map(|i| [i % 3, i / 3 % 3, i / 9])
            .filter(|p| p[0] != p[1] && p[1] != p[2] && p[0] != p[2]);
        for perm in permutations {
            for flips in 0..8u8 {
                let mut image = 0u8;
                for cell in 0..8u8 {
                    if self.0 >> cell & 1 == 0 {
                        continue;
                    }
                    let mut to = 0u8;
                    for (axis, &target) in perm.iter().enumerate() {
                        let bit = (cell >> axis & 1) ^ (flips >> axis & 1);
                        to |= bit << target;
                    }
                    image |= 1 << to;
                }
                best = best.min(image);
            }
        }
        Configuration(best)
    }

    /// One mask per class of rotations and reflections (22 of them).
    pub fn classes() -> Vec<Configuration> {
        let mut out: Vec<Configuration> =
            (0..=255u8).map(|m| Configuration(m).canonical()).collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The block cell with index `i`.
    pub fn block_cell(i: u8) -> CellKey {
        let size = ROOT_UNITS >> BLOCK_LEVEL;
        CellKey {
            level: BLOCK_LEVEL,
            origin: [0, 1, 2].map(|axis| (3 + (i as u32 >> axis & 1)) * size),
        }
    }

    /// A short description for tables.
    pub fn describe(self) -> String {
        format!("{} of 8 split ({:08b})", self.0.count_ones(), self.0)
    }
}

/// The worst tet of one rule: its extremes and the cuts reaching them.
#[derive(Clone, Copy, Debug)]
pub struct Worst {
    pub count: usize,
    pub inverted: usize,
    pub min: f64,
    pub min_cut: Option<Cut>,
    pub max: f64,
    pub max_cut: Option<Cut>,
}

impl Default for Worst {
    fn default() -> Self {
        Worst {
            count: 0,
            inverted: 0,
            min: 180.0,
            min_cut: None,
            max: 0.0,
            max_cut: None,
        }
    }
}

impl Worst {
    fn add(&mut self, lo: f64, hi: f64, positive: bool, cut: Cut) {
        self.count += 1;
        if !positive {
            self.inverted += 1;
        }
        if lo < self.min {
            self.min = lo;
            self.min_cut = Some(cut);
        }
        if hi > self.max {
            self.max = hi;
            self.max_cut = Some(cut);
        }
    }

    /// Folds another record in.
    pub fn merge(&mut self, other: &Worst) {
        self.count += other.count;
        self.inverted += other.inverted;
        if other.min < self.min {
            self.min = other.min;
            self.min_cut = other.min_cut;
        }
        if other.max > self.max {
            self.max = other.max;
            self.max_cut = other.max_cut;
        }
    }
}

/// One cut of one configuration: the mask in its own orientation and the plane (`None`: no
/// surface at all).
#[derive(Clone, Copy, Debug)]
pub struct Cut {
    pub configuration: Configuration,
    pub plane: Option<Plane>,
}

/// What one run measured: the worst tet per rule, and what broke validity in the block.
#[derive(Clone, Debug, Default)]
pub struct Outcome {
    pub rules: HashMap<Rule, Worst>,
    pub problems: Vec<String>,
}

impl Outcome {
    /// Folds another outcome in.
    pub fn merge(&mut self, other: &Outcome) {
        for (rule, worst) in &other.rules {
            self.rules.entry(*rule).or_default().merge(worst);
        }
        self.problems.extend(other.problems.iter().cloned());
    }

    /// The worst extremes over every rule: (min, max).
    pub fn range(&self) -> (f64, f64) {
        self.rules
            .values()
            .fold((180.0, 0.0), |(lo, hi), w| (lo.min(w.min), hi.max(w.max)))
    }
}

/// The root box of every run.
pub fn domain() -> Domain {
    Domain {
        dim: 3,
        origin: DVec3::ZERO,
        root_size: 1.0,
    }
}

/// The block's centre vertex (the corner all eight block cells share).
pub const CENTRE: DVec3 = DVec3::splat(0.5);

/// Meshes one configuration cut by `plane` (none: a plane far outside the root) with the real
/// stages after refine (quality off), and classifies the tets in the block.
pub fn run(
    configuration: Configuration,
    plane: Option<Plane>,
    options: &Options,
) -> Result<Outcome> {
    let mut pipeline = build(configuration, plane, options)?;
    pipeline.run().expect("the stages run on a configuration");
    let cut = Cut {
        configuration,
        plane,
    };
    Ok(classify(pipeline.world_mut(), cut, plane))
}

/// The pipeline of one run, not run yet (to inspect a case stage by stage).
pub fn build(
    configuration: Configuration,
    plane: Option<Plane>,
    options: &Options,
) -> Result<crate::pipeline::Pipeline> {
    let boundary = plane.unwrap_or(Plane {
        normal: DVec3::Z,
        offset: 10.0,
    });
    let mask = configuration.0;
    let refine = move |world: &mut World| {
        ensure_root(world);
        if world.resource::<CellIndex>().0.len() > 1 {
            return; // a rerun keeps the tree
        }
        // Level 2 everywhere, level 3 in [1/4, 3/4]^3 (the block and its shell).
        for level in 0..BLOCK_LEVEL {
            let index = world.resource::<CellIndex>();
            let leaves: Vec<Entity> = index
                .0
                .iter()
                .filter(|(k, _)| {
                    let quarter = ROOT_UNITS / 4;
                    level < 2
                        || k.origin
                            .iter()
                            .all(|&c| (quarter..3 * quarter).contains(&c))
                })
                .map(|(_, &e)| e)
                .collect();
            split_leaves(world, &leaves);
        }
        let index = world.resource::<CellIndex>();
        let chosen: Vec<Entity> = (0..8u8)
            .filter(|i| mask >> i & 1 == 1)
            .map(|i| index.0[&Configuration::block_cell(i)])
            .collect();
        split_leaves(world, &chosen);
    };
    let options = Options {
        quality: false,
        ..options.clone()
    };
    crate::tet::pipeline_over(World::new(), domain(), Arc::new(boundary), &options, refine)
}

/// What a mesh vertex is.
#[derive(Clone, Copy, Debug)]
enum Kind {
    Grid {
        inside_block: bool,
        sign: Sign,
        moved: bool,
    },
    Minimizer {
        cell: Entity,
        on_surface: bool,
        extra: bool,
    },
    New,
}

fn classify(world: &mut World, cut: Cut, plane: Option<Plane>) -> Outcome {
    let domain = domain();
    let mesh: TetMesh = world.resource::<MeshOutput<4>>().0.clone();
    let mut kinds = vec![Kind::New; mesh.vertices.len()];
    let (lo, hi) = (3 * ROOT_UNITS / 8, 5 * ROOT_UNITS / 8);
    for (id, point, sign, at) in world
        .query::<(&VertexId, &GridPoint, &Sign, &Position)>()
        .iter(world)
    {
        let c = point.key.coords();
        kinds[id.0 as usize] = Kind::Grid {
            inside_block: c.iter().all(|&x| (lo..=hi).contains(&x)),
            sign: *sign,
            moved: at.0 != domain.position(point.key),
        };
    }
    for (id, m) in world.query::<(&VertexId, &Minimizer)>().iter(world) {
        kinds[id.0 as usize] = Kind::Minimizer {
            cell: m.cell,
            on_surface: m.on_boundary,
            extra: m.extra,
        };
    }
    let primary_of: HashMap<Entity, u32> = world
        .query::<(&VertexId, &Minimizer)>()
        .iter(world)
        .filter(|(_, m)| !m.extra)
        .map(|(id, m)| (m.cell, id.0))
        .collect();
    let is_grid = |v: u32| matches!(kinds[v as usize], Kind::Grid { .. });
    let is_minimizer = |v: u32| matches!(kinds[v as usize], Kind::Minimizer { .. });
    // Rings: tets around each edge of two grid points; bases of sign-change tets.
    let mut edge_ring: HashMap<(u32, u32), u8> = HashMap::new();
    let mut bases: HashMap<[u32; 3], Vec<u32>> = HashMap::new();
    for t in &mesh.elements {
        let grid: Vec<u32> = t.iter().copied().filter(|&v| is_grid(v)).collect();
        if grid.len() == 2 {
            *edge_ring
                .entry((grid[0].min(grid[1]), grid[0].max(grid[1])))
                .or_default() += 1;
        } else if grid.len() == 1 && t.iter().filter(|&&v| is_minimizer(v)).count() == 3 {
            let mut base: Vec<u32> = t.iter().copied().filter(|&v| v != grid[0]).collect();
            base.sort_unstable();
            bases
                .entry([base[0], base[1], base[2]])
                .or_default()
                .push(grid[0]);
        }
    }
    let mut outcome = Outcome::default();
    let faces = face_table(&mesh);
    for (e, t) in mesh.elements.iter().enumerate() {
        let in_block = t.iter().all(|&v| match kinds[v as usize] {
            Kind::Grid { inside_block, .. } => inside_block,
            _ => true,
        });
        let has_new = t.iter().any(|&v| matches!(kinds[v as usize], Kind::New));
        let on_root = t.iter().any(|&v| {
            let p = mesh.vertices[v as usize];
            matches!(kinds[v as usize], Kind::New)
                && (p.cmple(DVec3::ZERO).any() || p.cmpge(DVec3::ONE).any())
        });
        if !in_block || on_root {
            continue;
        }
        let grid: Vec<u32> = t.iter().copied().filter(|&v| is_grid(v)).collect();
        let extras: Vec<Entity> = t
            .iter()
            .filter_map(|&v| match kinds[v as usize] {
                Kind::Minimizer {
                    cell, extra: true, ..
                } => Some(cell),
                _ => None,
            })
            .collect();
        let rule = if has_new {
            Rule::FaceSplit
        } else if let Some(cell) = extras.first() {
            if t.contains(&primary_of[cell]) {
                Rule::Filler
            } else {
                Rule::ExtraCone
            }
        } else if grid.len() == 2 {
            let ring = edge_ring[&(grid[0].min(grid[1]), grid[0].max(grid[1]))];
            let ends: Vec<(Sign, bool)> = grid
                .iter()
                .map(|&v| match kinds[v as usize] {
                    Kind::Grid { sign, moved, .. } => (sign, moved),
                    _ => unreachable!(),
                })
                .collect();
            let surface_minimizer = t.iter().any(|&v| {
                matches!(
                    kinds[v as usize],
                    Kind::Minimizer {
                        on_surface: true,
                        ..
                    }
                )
            });
            if ends.iter().all(|e| e.0.is_zero()) {
                Rule::SurfaceEdge
            } else if surface_minimizer || ends.iter().any(|e| e.1) {
                if ring == 3 {
                    Rule::Ring3NearSurface
                } else {
                    Rule::Ring4NearSurface
                }
            } else if ring == 3 {
                Rule::Ring3
            } else {
                Rule::Ring4
            }
        } else if grid.len() == 1 {
            let p = grid[0];
            let mut base: Vec<u32> = t.iter().copied().filter(|&v| v != p).collect();
            base.sort_unstable();
            let q = bases[&[base[0], base[1], base[2]]]
                .iter()
                .copied()
                .find(|&g| g != p);
            // The ring: every minimizer of a sign-change tet at p whose base also meets q.
            let mut ring: Vec<u32> = bases
                .iter()
                .filter(|(_, ends)| ends.contains(&p) && q.is_some_and(|q| ends.contains(&q)))
                .flat_map(|(b, _)| b.iter().copied())
                .collect();
            ring.sort_unstable();
            ring.dedup();
            let sign = |v: u32| match kinds[v as usize] {
                Kind::Grid { sign, .. } => sign,
                _ => unreachable!(),
            };
            let sign_change =
                q.is_some_and(|q| !sign(p).is_zero() && !sign(q).is_zero() && sign(p) != sign(q));
            if !sign_change {
                Rule::EdgeRemoval
            } else if ring.len() == 3 {
                Rule::SignChangeTet
            } else {
                Rule::SignChangePyramid
            }
        } else if grid.len() == 3 {
            Rule::FaceTriangulated
        } else {
            Rule::Other
        };
        let points = t.map(|v| mesh.vertices[v as usize]);
        let positive = signed_measure(points) > 0.0;
        let angles = dihedral_angles(points[0], points[1], points[2], points[3]);
        let (lo, hi) = if positive {
            (
                angles.iter().copied().fold(180.0, f64::min),
                angles.iter().copied().fold(0.0, f64::max),
            )
        } else {
            (0.0, 180.0)
        };
        outcome
            .rules
            .entry(rule)
            .or_default()
            .add(lo, hi, positive, cut);
        check_faces(&mesh, &faces, e, plane, &mut outcome.problems, cut);
    }
    outcome
}

/// Faces by their sorted vertices: (element, parity of its outward orientation).
type FaceTable = HashMap<[u32; 3], Vec<(usize, bool)>>;

/// The outward faces of a positively ordered tet.
fn outward_faces(t: [u32; 4]) -> [[u32; 3]; 4] {
    let [a, b, c, d] = t;
    [[a, c, b], [a, b, d], [a, d, c], [b, c, d]]
}

/// A face as its sorted vertices and the parity of the sort.
fn sorted_face(f: [u32; 3]) -> ([u32; 3], bool) {
    let mut s = f;
    let mut odd = false;
    for i in 0..3 {
        for j in 0..2 - i {
            if s[j] > s[j + 1] {
                s.swap(j, j + 1);
                odd = !odd;
            }
        }
    }
    (s, odd)
}

fn face_table(mesh: &TetMesh) -> FaceTable {
    let mut table = FaceTable::new();
    for (e, t) in mesh.elements.iter().enumerate() {
        for f in outward_faces(*t) {
            let (key, odd) = sorted_face(f);
            table.entry(key).or_default().push((e, odd));
        }
    }
    table
}

/// DESIGN.md §3 items 1-2 around element `e`: positive, each face shared by exactly one other
/// element with the opposite orientation, and faces between the regions on the surface.
fn check_faces(
    mesh: &TetMesh,
    faces: &FaceTable,
    e: usize,
    plane: Option<Plane>,
    problems: &mut Vec<String>,
    cut: Cut,
) {
    let t = mesh.elements[e];
    let at = |v: u32| mesh.vertices[v as usize];
    if signed_measure(t.map(at)) <= 0.0 {
        problems.push(format!("{cut:?}: tet {t:?} is not positive"));
    }
    for f in outward_faces(t) {
        let (key, odd) = sorted_face(f);
        let shared = &faces[&key];
        let other = shared.iter().find(|&&(o, _)| o != e);
        match (shared.len(), other) {
            (2, Some(&(o, other_odd))) if other_odd != odd => {
                if mesh.regions[o] != mesh.regions[e] {
                    let on_surface =
                        plane.is_some_and(|p| key.iter().all(|&v| p.distance(at(v)) <= 1e-9));
                    if !on_surface {
                        problems.push(format!(
                            "{cut:?}: face {key:?} between the regions is off the surface"
                        ));
                    }
                }
            }
            _ => problems.push(format!(
                "{cut:?}: face {key:?} of tet {t:?} is shared by {} elements or overlaps",
                shared.len()
            )),
        }
    }
}

/// `count` unit normals spread over the sphere (a Fibonacci lattice, so the sweep is the same
/// on every run).
pub fn normals(count: usize) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / count as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            DVec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

/// The cuts of a sweep: no surface, then planes with each normal through the centre vertex
/// moved along the normal by each of `offsets` fine cells (a fine cell is 1/16).
pub fn cuts(normal_count: usize, offsets: &[f64]) -> Vec<Option<Plane>> {
    let mut out = vec![None];
    for n in normals(normal_count) {
        for &t in offsets {
            out.push(Some(Plane::through(CENTRE + n * (t / 16.0), n)));
        }
    }
    out
}

/// Runs each configuration with every cut and folds the outcomes per configuration class.
/// All 256 masks test every orientation of the code; the 22 [`Configuration::classes`] with
/// normals over the whole sphere cover the same cases up to symmetry.
pub fn sweep(
    configurations: &[Configuration],
    cuts: &[Option<Plane>],
    options: &Options,
) -> Result<Vec<(Configuration, Outcome)>> {
    use rayon::prelude::*;
    let runs: Vec<(Configuration, Outcome)> = configurations
        .par_iter()
        .map(|&configuration| {
            let mut total = Outcome::default();
            for &plane in cuts {
                total.merge(&run(configuration, plane, options)?);
            }
            Ok((configuration.canonical(), total))
        })
        .collect::<Result<_>>()?;
    let mut classes: Vec<(Configuration, Outcome)> = Vec::new();
    for (class, outcome) in runs {
        match classes.iter_mut().find(|(c, _)| *c == class) {
            Some((_, total)) => total.merge(&outcome),
            None => classes.push((class, outcome)),
        }
    }
    classes.sort_by_key(|(c, _)| *c);
    Ok(classes)
}

/// The guarantee table in Markdown: per configuration class and rule, the count, the worst
/// minimum and maximum dihedral angle and the cuts reaching them; then the worst per rule
/// over all configurations.
pub fn table(classes: &[(Configuration, Outcome)]) -> String {
    let cut_text = |cut: &Option<Cut>| match cut {
        None => String::from("-"),
        Some(Cut {
            configuration,
            plane: None,
        }) => format!("{:08b}, no cut", configuration.0),
        Some(Cut {
            configuration,
            plane: Some(p),
        }) => format!(
            "{:08b}, n = ({:.4}, {:.4}, {:.4}), n·x = {:.5}",
            configuration.0, p.normal.x, p.normal.y, p.normal.z, p.offset
        ),
    };
    let row = |out: &mut String, name: &str, rule: Rule, w: &Worst| {
        out.push_str(&format!(
            "| {name} | {} | {} | {} | {:.2} | {} | {:.2} | {} |\n",
            rule.name(),
            w.count,
            w.inverted,
            w.min,
            cut_text(&w.min_cut),
            w.max,
            cut_text(&w.max_cut)
        ));
    };
    let header = "| configuration | rule | tets | inverted | worst min | cut | worst max | cut |\n\
                  |---|---|---|---|---|---|---|---|\n";
    let mut total = Outcome::default();
    let mut out = String::from("### Worst tet per rule, all configurations\n\n");
    for (_, o) in classes {
        total.merge(o);
    }
    out.push_str(header);
    for rule in Rule::ALL {
        if let Some(w) = total.rules.get(&rule) {
            row(&mut out, "all", rule, w);
        }
    }
    out.push_str("\n### Per configuration class\n\n");
    out.push_str(header);
    for (c, o) in classes {
        for rule in Rule::ALL {
            if let Some(w) = o.rules.get(&rule) {
                row(&mut out, &c.describe(), rule, w);
            }
        }
    }
    out
}

/// The cuts of the quick sweep the tests run; the dense sweep includes them, so the table's
/// bounds cover the tests' cases.
pub fn quick_cuts() -> Vec<Option<Plane>> {
    cuts(8, &[-0.61, 0.23, 1.07])
}
