//! GeoJSON reader (RFC 7946 structure, parsed with serde_json): the rings of every
//! `Polygon` and `MultiPolygon`, found at the top level, in a `Feature`, a
//! `FeatureCollection` or a (nested) `GeometryCollection`.
//!
//! Every ring, outer boundary or hole, becomes one polygonal [`Contour`]. Points, lines and
//! features without geometry are ignored. Positions are `[x, y]` or `[x, y, z]` (z, and any
//! further number, is ignored). Polygons are numbered from 1 in document order and rings
//! from 1 within their polygon (ring 1 is the outer boundary) in error messages.

use std::path::Path;

use glam::DVec2;
use serde_json::Value;

use crate::error::{Error, Result};
use crate::geometry::contour::Contour;

/// Reads the polygon rings of a GeoJSON document. Returns an empty list when it holds no
/// polygon (the caller reports that).
pub fn read(path: &Path, text: &str) -> Result<Vec<Contour>> {
    let value: Value = serde_json::from_str(text).map_err(|e| Error::Parse {
        path: path.to_owned(),
        message: format!("not valid JSON: {e}"),
    })?;
    let mut reader = Reader {
        path,
        contours: Vec::new(),
        polygons: 0,
    };
    reader.object(&value, "the document")?;
    Ok(reader.contours)
}

struct Reader<'a> {
    path: &'a Path,
    contours: Vec<Contour>,
    /// Polygons seen so far (for messages).
    polygons: usize,
}

impl Reader<'_> {
    fn parse_error(&self, message: String) -> Error {
        Error::Parse {
            path: self.path.to_owned(),
            message,
        }
    }

    fn invalid(&self, message: String) -> Error {
        Error::InvalidInput {
            path: self.path.to_owned(),
            message,
        }
    }

    /// Any GeoJSON object: a feature collection, a feature or a geometry.
    fn object(&mut self, value: &Value, what: &str) -> Result<()> {
        let Some(object) = value.as_object() else {
            return Err(self.parse_error(format!("{what} is not a GeoJSON object")));
        };
        let kind = match object.get("type") {
            Some(Value::String(kind)) => kind.as_str(),
            Some(_) => return Err(self.parse_error(format!("{what}: \"type\" is not a string"))),
            None => return Err(self.parse_error(format!("{what} has no \"type\" member"))),
        };
        let member = |name: &str| {
            object
                .get(name)
                .ok_or_else(|| self.parse_error(format!("{what}: {kind} has no \"{name}\" member")))
        };
        match kind {
            "FeatureCollection" => {
                let features = self.array(member("features")?, &format!("{what}: features"))?;
                for (i, feature) in features.iter().enumerate() {
                    self.object(feature, &format!("feature {}", i + 1))?;
                }
            }
            "Feature" => match object.get("geometry") {
                None | Some(Value::Null) => {}
                Some(geometry) => self.object(geometry, &format!("{what}: geometry"))?,
            },
            "GeometryCollection" => {
                let geometries =
                    self.array(member("geometries")?, &format!("{what}: geometries"))?;
                for (i, geometry) in geometries.iter().enumerate() {
                    self.object(geometry, &format!("{what}: geometry {}", i + 1))?;
                }
            }
            "Polygon" => {
                let rings = self.array(member("coordinates")?, &format!("{what}: coordinates"))?;
                self.polygon(rings, what)?;
            }
            "MultiPolygon" => {
                let polygons =
                    self.array(member("coordinates")?, &format!("{what}: coordinates"))?;
                for polygon in polygons {
                    let rings = self.array(polygon, &format!("{what}: coordinates"))?;
                    self.polygon(rings, what)?;
                }
            }
            "Point" | "MultiPoint" | "LineString" | "MultiLineString" => {}
            other => {
                return Err(self.parse_error(format!("{what}: unknown GeoJSON type \"{other}\"")));
            }
        }
        Ok(())
    }

    fn array<'v>(&self, value: &'v Value, what: &str) -> Result<&'v Vec<Value>> {
        value
            .as_array()
            .ok_or_else(|| self.parse_error(format!("{what} is not an array")))
    }

    fn polygon(&mut self, rings: &[Value], what: &str) -> Result<()> {
        self.polygons += 1;
        let polygon = self.polygons;
        for (r, ring) in rings.iter().enumerate() {
            let ring_no = r + 1;
            let name = format!("ring {ring_no} of polygon {polygon}");
            let positions = self.array(ring, &format!("{what}: {name}"))?;
            let mut points = Vec::with_capacity(positions.len());
            for (k, position) in positions.iter().enumerate() {
                points.push(
                    self.position(position, &format!("{what}: position {} of {name}", k + 1))?,
                );
            }
            if points.first() != points.last() {
                return Err(self.invalid(format!(
                    "{name} is not closed (first and last positions differ)"
                )));
            }
            points.pop();
            points.dedup();
            while points.len() > 1 && points.first() == points.last() {
                points.pop();
            }
            let mut distinct = points.clone();
            // Coordinates are finite: partial_cmp is total here (and equates 0 and -0).
            distinct.sort_by(|p, q| {
                let by = |a: f64, b: f64| a.partial_cmp(&b).unwrap_or(std::cmp::Ordering::Equal);
                by(p.x, q.x).then(by(p.y, q.y))
            });
            distinct.dedup();
            if distinct.len() < 3 {
                return Err(self.invalid(format!(
                    "degenerate ring {ring_no} of polygon {polygon}: fewer than 3 distinct points"
                )));
            }
            if is_flat(&points) {
                return Err(self.invalid(format!(
                    "degenerate ring {ring_no} of polygon {polygon}: all points on one line (zero area)"
                )));
            }
            self.contours.push(Contour::polygon(&points));
        }
        Ok(())
    }

    fn position(&self, value: &Value, what: &str) -> Result<DVec2> {
        let numbers = self.array(value, what)?;
        if numbers.len() < 2 {
            return Err(self.parse_error(format!(
                "{what} has {} coordinate(s), expected at least 2",
                numbers.len()
            )));
        }
        let mut xy = [0.0; 2];
        for (slot, number) in xy.iter_mut().zip(numbers) {
            *slot = number.as_f64().ok_or_else(|| {
                self.parse_error(format!("{what}: coordinate {number} is not a number"))
            })?;
            if !slot.is_finite() {
                return Err(self.invalid(format!("{what}: coordinate is not finite")));
            }
        }
        Ok(DVec2::new(xy[0], xy[1]))
    }
}

/// True when every point lies on the line through the first point and the point farthest
/// from it (up to a relative 1e-12): the ring encloses nothing.
fn is_flat(points: &[DVec2]) -> bool {
    let start = points[0];
    let far = points
        .iter()
        .copied()
        .max_by(|p, q| {
            p.distance_squared(start)
                .total_cmp(&q.distance_squared(start))
        })
        .unwrap_or(start);
    let length = far.distance(start);
    if length == 0.0 {
        return true;
    }
    let direction = (far - start) / length;
    points
        .iter()
        .all(|&p| direction.perp_dot(p - start).abs() <= 1e-12 * length)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::contour::Segment;

    fn read_str(text: &str) -> Result<Vec<Contour>> {
        read(Path::new("test.geojson"), text)
    }

    fn points(c: &Contour) -> Vec<[f64; 2]> {
        c.segments.iter().map(|s| s.start().to_array()).collect()
    }

    const SQUARE: &str = "[[0,0],[4,0],[4,4],[0,4],[0,0]]";
    const HOLE: &str = "[[1,1],[1,2],[2,2],[2,1],[1,1]]";

    /// Coordinates are read to the bit: a grid point exactly on an input vertex must stay
    /// exactly on it, or a file and the same arrays in memory give different meshes.
    #[test]
    fn coordinates_round_trip_exactly() {
        // Shortest round-trip decimals of many awkward doubles (serde_json's default float
        // parser is off by an ulp on some of them).
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let ring: Vec<[f64; 2]> = (0..2000).map(|_| [next(), next()]).collect();
        let text: Vec<String> = ring
            .iter()
            .chain(std::iter::once(&ring[0]))
            .map(|p| format!("[{:?},{:?}]", p[0], p[1]))
            .collect();
        let c = read_str(&format!(
            r#"{{"type":"Polygon","coordinates":[[{}]]}}"#,
            text.join(",")
        ))
        .unwrap();
        assert_eq!(points(&c[0]), ring);
    }

    #[test]
    fn polygon_with_hole() {
        let c = read_str(&format!(
            r#"{{"type":"Polygon","coordinates":[{SQUARE},{HOLE}]}}"#
        ))
        .unwrap();
        assert_eq!(c.len(), 2);
        assert_eq!(
            points(&c[0]),
            vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]
        );
        assert_eq!(points(&c[1]).len(), 4);
        // Closed: the last segment returns to the first point.
        assert_eq!(
            c[0].segments[3],
            Segment::Line(DVec2::new(0.0, 4.0), DVec2::new(0.0, 0.0))
        );
    }

    #[test]
    fn multipolygon_feature_collection_and_geometry_collection() {
        let text = format!(
            r#"{{"type":"FeatureCollection","features":[
                {{"type":"Feature","properties":{{}},"geometry":
                    {{"type":"MultiPolygon","coordinates":[[{SQUARE}],[{SQUARE},{HOLE}]]}}}},
                {{"type":"Feature","properties":null,"geometry":null}},
                {{"type":"Feature","geometry":{{"type":"GeometryCollection","geometries":[
                    {{"type":"Point","coordinates":[1,2]}},
                    {{"type":"LineString","coordinates":[[1,2],[3,4]]}},
                    {{"type":"GeometryCollection","geometries":[
                        {{"type":"Polygon","coordinates":[{SQUARE}]}}]}}]}}}}
            ]}}"#
        );
        assert_eq!(read_str(&text).unwrap().len(), 4);
        let single = format!(
            r#"{{"type":"Feature","geometry":{{"type":"Polygon","coordinates":[{SQUARE}]}}}}"#
        );
        assert_eq!(read_str(&single).unwrap().len(), 1);
    }

    #[test]
    fn lines_and_points_only_give_nothing() {
        let text = r#"{"type":"GeometryCollection","geometries":[
            {"type":"Point","coordinates":[1,2]},
            {"type":"MultiLineString","coordinates":[[[1,2],[3,4]]]}]}"#;
        assert!(read_str(text).unwrap().is_empty());
        assert!(
            read_str(r#"{"type":"FeatureCollection","features":[]}"#)
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn third_coordinate_is_ignored_and_duplicates_dropped() {
        let c = read_str(
            r#"{"type":"Polygon","coordinates":[[[0,0,5],[0,0,6],[1,0,5],[1,1,5],[1,1,2],[0,0,7]]]}"#,
        )
        .unwrap();
        assert_eq!(points(&c[0]), vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]);
    }

    #[test]
    fn open_ring_is_invalid() {
        let e = read_str(&format!(
            r#"{{"type":"MultiPolygon","coordinates":[[{SQUARE}],[{SQUARE},[[1,1],[1,2],[2,2]]]]}}"#
        ))
        .unwrap_err();
        match e {
            Error::InvalidInput { message, .. } => assert_eq!(
                message,
                "ring 2 of polygon 2 is not closed (first and last positions differ)"
            ),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn degenerate_rings_are_invalid() {
        for ring in [
            "[]",
            "[[0,0],[1,1],[0,0]]",
            "[[0,0],[1,1],[1,1],[0,0],[0,0]]",
            "[[0,0],[1,1],[0,0],[1,1],[0,0]]",
            "[[0,0],[1,1],[2,2],[0,0]]",
        ] {
            let e =
                read_str(&format!(r#"{{"type":"Polygon","coordinates":[{ring}]}}"#)).unwrap_err();
            assert!(
                matches!(&e, Error::InvalidInput { message, .. } if message.starts_with("degenerate ring 1 of polygon 1")),
                "{ring}: {e}"
            );
        }
    }

    #[test]
    fn bad_coordinates_are_errors() {
        let e = read_str(r#"{"type":"Polygon","coordinates":[[[0,0],["a",1],[1,1],[0,0]]]}"#)
            .unwrap_err();
        assert!(
            matches!(&e, Error::Parse { message, .. } if message.contains("not a number")),
            "{e}"
        );
        let e =
            read_str(r#"{"type":"Polygon","coordinates":[[[0],[1,0],[1,1],[0]]]}"#).unwrap_err();
        assert!(matches!(e, Error::Parse { .. }), "{e}");
        let e = read_str(r#"{"type":"Polygon","coordinates":[[[0,0],[1e400,0],[1,1],[0,0]]]}"#)
            .unwrap_err();
        assert!(matches!(e, Error::Parse { .. }), "{e}");
        // JSON has no NaN: serde_json's message and line are reported.
        let e = read_str("{\"type\":\"Polygon\",\n\"coordinates\":[[[0,0],[NaN,0],[1,1],[0,0]]]}")
            .unwrap_err();
        assert!(
            matches!(&e, Error::Parse { message, .. } if message.starts_with("not valid JSON") && message.contains("line 2")),
            "{e}"
        );
    }

    #[test]
    fn malformed_documents_are_parse_errors() {
        for text in [
            "[1, 2]",
            r#"{"coordinates":[]}"#,
            r#"{"type":"Polygon"}"#,
            r#"{"type":"Polygon","coordinates":{}}"#,
            r#"{"type":"Topology","objects":{}}"#,
            r#"{"type":"FeatureCollection","features":[3]}"#,
            "{",
        ] {
            assert!(matches!(read_str(text), Err(Error::Parse { .. })), "{text}");
        }
    }
}
