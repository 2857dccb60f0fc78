//! User options shared by the 2D and 3D meshers.

use crate::error::{Error, Result};
pub use crate::geometry::repair::FillRule;
use crate::mesh::Region;

/// Which side(s) of the boundary to mesh.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RegionSelection {
    /// Only the region enclosed by the input (the default).
    #[default]
    Interior,
    /// Only the region between the input and the root box.
    Exterior,
    /// Both, tagged 1 (inside) and 2 (outside), sharing their boundary vertices.
    Both,
}

impl RegionSelection {
    /// True when elements of `region` are kept.
    pub fn keeps(self, region: Region) -> bool {
        match self {
            RegionSelection::Interior => region == Region::Interior,
            RegionSelection::Exterior => region == Region::Exterior,
            RegionSelection::Both => true,
        }
    }
}

impl std::str::FromStr for RegionSelection {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "interior" => Ok(RegionSelection::Interior),
            "exterior" => Ok(RegionSelection::Exterior),
            "both" => Ok(RegionSelection::Both),
            other => Err(format!(
                "unknown region '{other}' (expected interior, exterior or both)"
            )),
        }
    }
}

/// How the 3D mesher tells inside from outside.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum InsideTest {
    /// The surface must be closed, manifold and not cut through itself; anything else is
    /// refused (the default).
    #[default]
    Strict,
    /// Inside where the generalized winding number exceeds 1/2: open, overlapping and
    /// self-intersecting surfaces are meshed (overlapping shells as their union).
    Winding,
}

impl std::str::FromStr for InsideTest {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "strict" => Ok(InsideTest::Strict),
            "winding" => Ok(InsideTest::Winding),
            other => Err(format!(
                "unknown inside test '{other}' (expected strict or winding)"
            )),
        }
    }
}

/// Options of a meshing run. Start from [`Options::tri`] or [`Options::tet`]: the sensible
/// defaults differ by dimension, so there is no `Default`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Options {
    /// Region(s) to output.
    pub region: RegionSelection,
    /// Deepest level that refinement for the size function may reach (the root is level 0).
    pub max_level: u8,
    /// Every cell is split at least down to this level.
    pub min_level: u8,
    /// Geometric tolerance relative to the bounding-box diagonal: the chord error of the curve
    /// sampling in 2D, the feature-sensitive ERROR threshold in 3D.
    pub tolerance: f64,
    /// Worker threads; 0 uses every core.
    pub threads: usize,
    /// Insert extra minimizers in lopsided boundary cells (paper §3.3).
    pub extra_minimizers: bool,
    /// Run the quality stage after connect (vertex moves that never invert an element and keep
    /// boundary vertices on the input).
    pub quality: bool,
    /// 3D: how inside and outside are decided.
    pub inside: InsideTest,
    /// 2D: repair outlines the strict reading refuses (self-touching or crossing rings,
    /// zero-width spikes) by recomputing their fill; off keeps the refusal.
    pub repair: bool,
    /// 2D: the fill rule of the repair. `NonZero` always recomputes the fill, since it can
    /// differ from the even-odd reading of clean nested rings.
    pub fill: FillRule,
    /// Largest number of elements a run may make; larger runs are refused before they
    /// allocate. The default is [`crate::limits::default_max_elements`], from the memory
    /// available.
    pub max_elements: usize,
    /// Longest element edge allowed anywhere, in input units; the interior is refined to it
    /// and grades up to it from the boundary.
    pub max_size: Option<f64>,
    /// Cell side below which the size function (the tolerance) does not refine, in input
    /// units. Topology and repair refinement may still go below.
    pub min_size: Option<f64>,
    /// Root box as lowest and highest corner (z ignored in 2D); `None` puts a margin of a
    /// quarter of the input's extent around it.
    pub bbox: Option<([f64; 3], [f64; 3])>,
    /// How elements are tagged: inside/outside, or one tag per region between nested
    /// boundaries.
    pub regions: RegionMode,
    /// Told each stage as it starts (for a progress display); not part of reports.
    #[serde(skip)]
    pub progress: Option<ProgressHook>,
}

/// A callback told each stage as it starts, with the repair round (0 for the first run).
#[derive(Clone)]
pub struct ProgressHook(pub std::sync::Arc<dyn Fn(crate::pipeline::Stage, usize) + Send + Sync>);

impl std::fmt::Debug for ProgressHook {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ProgressHook")
    }
}

/// How elements get their region tags.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RegionMode {
    /// Tag 1 inside the input (even-odd rule), tag 2 outside.
    #[default]
    Parity,
    /// Each region enclosed directly by input component k (input order) gets its own tag, so
    /// a shell's cavity or a part inside a part is a material of its own; the outside is 2.
    Nested,
}

impl std::str::FromStr for RegionMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "parity" => Ok(RegionMode::Parity),
            "nested" => Ok(RegionMode::Nested),
            other => Err(format!(
                "unknown region mode '{other}' (expected parity or nested)"
            )),
        }
    }
}

impl Options {
    /// Defaults for the 2D mesher.
    pub fn tri() -> Options {
        Options {
            region: RegionSelection::Interior,
            max_level: 10,
            min_level: 3,
            tolerance: 1e-3,
            threads: 0,
            extra_minimizers: true,
            quality: true,
            inside: InsideTest::Strict,
            repair: true,
            fill: FillRule::EvenOdd,
            max_elements: crate::limits::default_max_elements(),
            max_size: None,
            min_size: None,
            bbox: None,
            regions: RegionMode::Parity,
            progress: None,
        }
    }

    /// Defaults for the 3D mesher: the octree grows as the cube of its resolution, so it
    /// stops four levels earlier than the quadtree.
    pub fn tet() -> Options {
        Options {
            max_level: 6,
            ..Options::tri()
        }
    }

    /// Sets `max_level`, lowering `min_level` to it when above: what `--max-level` does.
    pub fn set_max_level(&mut self, level: u8) {
        self.max_level = level;
        self.min_level = self.min_level.min(level);
    }

    /// Sets the root box from `2 * dimension` numbers, lowest corner first: what `--box` (and
    /// the Python `box` keyword) take. Whether it contains the input is checked when meshing.
    /// The error says what is wrong, for the caller to prefix with its name for the option.
    pub fn set_bbox(
        &mut self,
        values: &[f64],
        dimension: usize,
    ) -> std::result::Result<(), String> {
        if values.len() != 2 * dimension {
            return Err(format!(
                "takes {} numbers, lowest corner first (got {})",
                2 * dimension,
                values.len()
            ));
        }
        let corner = |v: &[f64]| [v[0], v[1], if dimension == 3 { v[2] } else { 0.0 }];
        self.bbox = Some((corner(&values[..dimension]), corner(&values[dimension..])));
        Ok(())
    }
}

/// Deepest level the tree may ever reach, whatever the options.
pub const LEVEL_LIMIT: u8 = crate::components::keys::MAX_DEPTH - 2;

impl Options {
    /// The regions the mesher keeps (`[interior, exterior]`), which the stages build and
    /// improve. Nested materials do not follow the two sides, so they keep both.
    pub fn kept_regions(&self) -> [bool; 2] {
        match (self.regions, self.region) {
            (RegionMode::Parity, RegionSelection::Interior) => [true, false],
            (RegionMode::Parity, RegionSelection::Exterior) => [false, true],
            _ => [true, true],
        }
    }

    /// Checks ranges; returns a clear message for the first bad option.
    pub fn validate(&self) -> Result<()> {
        if self.max_level > LEVEL_LIMIT {
            return Err(Error::Options(format!(
                "max-level {} is above the limit {LEVEL_LIMIT}",
                self.max_level
            )));
        }
        if self.min_level > self.max_level {
            return Err(Error::Options(format!(
                "min-level {} is above max-level {}",
                self.min_level, self.max_level
            )));
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(Error::Options(format!(
                "tolerance {} must be a number in (0, 1)",
                self.tolerance
            )));
        }
        if self.max_elements == 0 {
            return Err(Error::Options("max-elements must be at least 1".into()));
        }
        if self.fill == FillRule::NonZero && !self.repair {
            return Err(Error::Options(
                "fill nonzero is applied by the repair, which no-repair turns off".into(),
            ));
        }
        for (name, size) in [("max-size", self.max_size), ("min-size", self.min_size)] {
            if let Some(h) = size.filter(|h| !(h.is_finite() && *h > 0.0)) {
                return Err(Error::Options(format!(
                    "{name} {h} must be a positive number"
                )));
            }
        }
        if let (Some(lo), Some(hi)) = (self.min_size, self.max_size)
            && lo > hi
        {
            return Err(Error::Options(format!(
                "min-size {lo} is above max-size {hi}"
            )));
        }
        Ok(())
    }

    /// Refuses options whose `min_level` alone makes more elements than `max_elements`
    /// (every cell is split to `min_level` before anything else is decided).
    pub fn check_min_level(&self, dim: usize) -> Result<()> {
        use crate::limits::{check, elements_for_leaves, leaves_at_level};
        let estimate = elements_for_leaves(dim, leaves_at_level(dim, self.min_level));
        check(
            estimate,
            self.max_elements,
            &format!("min-level {}", self.min_level),
        )
    }

    /// The options with `max_size` and `min_size` turned into tree levels for a root cell of
    /// side `root_size`: cells of side <= max-size everywhere (`min_level`), and the size
    /// function stopped before cells get smaller than min-size (`max_level`).
    pub fn resolved(&self, root_size: f64) -> Result<Options> {
        self.validate()?;
        let mut out = self.clone();
        // Level at which the side root_size / 2^level first satisfies `fits`.
        let level_of = |h: f64, round_up: bool| {
            let exact = (root_size / h).log2();
            let level = if round_up {
                (exact - 1e-9).ceil()
            } else {
                (exact + 1e-9).floor()
            };
            level.clamp(0.0, 255.0) as u32
        };
        let mut needed = 0;
        if let Some(h) = self.max_size {
            let level = level_of(h, true);
            if level > LEVEL_LIMIT as u32 {
                return Err(Error::Options(format!(
                    "max-size {h} needs tree level {level}, above the limit {LEVEL_LIMIT} \
                     for a root box of side {root_size}"
                )));
            }
            needed = level as u8;
            out.min_level = out.min_level.max(needed);
            out.max_level = out.max_level.max(needed);
        }
        if let Some(h) = self.min_size {
            let level = level_of(h, false).min(LEVEL_LIMIT as u32) as u8;
            if level < needed {
                return Err(Error::Options(format!(
                    "min-size {h} and max-size {} fall between two tree levels (cells of side \
                     {} and {}): let max-size be at least twice min-size",
                    self.max_size.unwrap_or(f64::NAN),
                    root_size / f64::from(1u32 << needed),
                    root_size / f64::from(1u32 << level),
                )));
            }
            out.max_level = out.max_level.min(level);
            out.min_level = out.min_level.min(out.max_level);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_dimension_has_its_defaults() {
        let (tri, tet) = (Options::tri(), Options::tet());
        assert!(tet.max_level < tri.max_level, "the octree stops earlier");
        assert!(tri.validate().is_ok() && tet.validate().is_ok());
        let mut options = Options::tet();
        options.set_max_level(2);
        assert_eq!((options.max_level, options.min_level), (2, 2));
        options.set_max_level(9);
        assert_eq!((options.max_level, options.min_level), (9, 2));
    }
}
