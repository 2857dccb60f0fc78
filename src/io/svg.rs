//! SVG reader: the outlines of `<path>`, `<polygon>`, `<polyline>`, `<rect>`, `<circle>` and
//! `<ellipse>` elements, with the `transform` of the element and of its ancestors applied.
//!
//! Every subpath becomes one closed [`Contour`] (open subpaths are closed with a line). Lines,
//! quadratic and cubic Béziers are kept as they are; elliptical arcs become cubic Béziers
//! (at most a quarter turn each). The y axis is flipped (`y_out = -y`) so that the drawing
//! is upright in y-up coordinates.
//!
//! Content of `<defs>`, `<clipPath>`, `<mask>`, `<symbol>`, `<pattern>` and `<marker>` is not
//! drawn by itself and is skipped, as are elements with `display="none"`. `<use>` references,
//! `<text>`, nested viewports (`<svg>` x/y/viewBox) and CSS styles are ignored.

use std::path::Path;
use std::str::FromStr;

use glam::DVec2;
use roxmltree::{Document, Node, ParsingOptions};
use svgtypes::{Length, LengthUnit, PointsParser, SimplePathSegment, SimplifyingPathParser};

use crate::error::{Error, Result};
use crate::geometry::contour::{Contour, Segment};

const SVG_NS: &str = "http://www.w3.org/2000/svg";

/// Control-arm length of the cubic Bézier closest to a quarter of the unit circle.
const KAPPA: f64 = 0.552_284_749_830_793_4;

/// Relative tolerance (to the extent of a subpath) under which points are taken as equal.
const REL_EPS: f64 = 1e-10;

/// Elements whose content is never drawn directly.
const SKIPPED: &[&str] = &[
    "defs",
    "clipPath",
    "mask",
    "symbol",
    "pattern",
    "marker",
    "foreignObject",
    "style",
    "script",
    "metadata",
];

/// Elements that draw an outline.
const SHAPES: &[&str] = &["path", "polygon", "polyline", "rect", "circle", "ellipse"];

/// Reads the closed outlines of an SVG document. Returns an empty list when the document
/// draws no closed outline (the caller reports that).
pub fn read(path: &Path, text: &str) -> Result<Vec<Contour>> {
    if nesting_depth(text) > MAX_DEPTH {
        return Err(Error::Parse {
            path: path.to_owned(),
            message: format!("elements are nested more than {MAX_DEPTH} levels deep"),
        });
    }
    // Many SVG files start with a DOCTYPE.
    let options = ParsingOptions {
        allow_dtd: true,
        ..ParsingOptions::default()
    };
    let doc = Document::parse_with_options(text, options).map_err(|e| Error::Parse {
        path: path.to_owned(),
        message: format!("not valid XML: {e}"),
    })?;
    let root = doc.root_element();
    if root.tag_name().name() != "svg" || !in_svg_namespace(root) {
        return Err(Error::Parse {
            path: path.to_owned(),
            message: format!(
                "not an SVG document: the root element is <{}>, expected <svg>",
                root.tag_name().name()
            ),
        });
    }
    let mut reader = Reader {
        path,
        doc: &doc,
        contours: Vec::new(),
        shapes: 0,
    };
    // Flip y last: it is the outermost map.
    let flip = Affine {
        a: 1.0,
        b: 0.0,
        c: 0.0,
        d: -1.0,
        e: 0.0,
        f: 0.0,
    };
    reader.visit(root, flip)?;
    Ok(reader.contours)
}

/// Deepest element nesting accepted: the XML parser recurses once per level.
const MAX_DEPTH: usize = 256;

/// The deepest element nesting of an XML text, by a quick scan of its tags (skipping
/// comments, CDATA, declarations, processing instructions and quoted attribute values).
/// Stops counting once past [`MAX_DEPTH`].
fn nesting_depth(text: &str) -> usize {
    let bytes = text.as_bytes();
    let find = |from: usize, pattern: &str| {
        text.get(from..)
            .and_then(|rest| rest.find(pattern))
            .map_or(bytes.len(), |at| from + at + pattern.len())
    };
    let (mut depth, mut deepest, mut i) = (0usize, 0usize, 0usize);
    while i < bytes.len() && deepest <= MAX_DEPTH {
        if bytes[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &text[i..];
        if rest.starts_with("<!--") {
            i = find(i + 4, "-->");
        } else if rest.starts_with("<![CDATA[") {
            i = find(i + 9, "]]>");
        } else if rest.starts_with("<?") {
            i = find(i + 2, "?>");
        } else if rest.starts_with("<!") {
            // A declaration; its internal subset (in brackets) may hold more of them.
            i = match rest.find(['[', '>']) {
                Some(at) if rest.as_bytes()[at] == b'[' => find(i + at, "]"),
                _ => find(i, ">"),
            };
        } else if rest.starts_with("</") {
            depth = depth.saturating_sub(1);
            i = find(i, ">");
        } else {
            // A start tag: find its end outside quoted attribute values.
            let mut j = i + 1;
            let mut quote = None;
            while j < bytes.len() {
                match (quote, bytes[j]) {
                    (None, b'"' | b'\'') => quote = Some(bytes[j]),
                    (Some(q), c) if c == q => quote = None,
                    (None, b'>') => break,
                    _ => {}
                }
                j += 1;
            }
            if bytes.get(j.wrapping_sub(1)) != Some(&b'/') {
                depth += 1;
                deepest = deepest.max(depth);
            }
            i = j + 1;
        }
    }
    deepest
}

fn in_svg_namespace(node: Node) -> bool {
    matches!(node.tag_name().namespace(), None | Some(SVG_NS))
}

/// The affine map `(x, y) -> (a x + c y + e, b x + d y + f)`, as in SVG's `matrix(a b c d e f)`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Affine {
    a: f64,
    b: f64,
    c: f64,
    d: f64,
    e: f64,
    f: f64,
}

impl Affine {
    /// `self ∘ inner`: applies `inner` first.
    fn then_inner(self, inner: Affine) -> Affine {
        Affine {
            a: self.a * inner.a + self.c * inner.b,
            b: self.b * inner.a + self.d * inner.b,
            c: self.a * inner.c + self.c * inner.d,
            d: self.b * inner.c + self.d * inner.d,
            e: self.a * inner.e + self.c * inner.f + self.e,
            f: self.b * inner.e + self.d * inner.f + self.f,
        }
    }

    fn apply(&self, p: DVec2) -> DVec2 {
        DVec2::new(
            self.a * p.x + self.c * p.y + self.e,
            self.b * p.x + self.d * p.y + self.f,
        )
    }

    fn apply_segment(&self, s: &Segment) -> Segment {
        match *s {
            Segment::Line(a, b) => Segment::Line(self.apply(a), self.apply(b)),
            Segment::Quad(a, b, c) => Segment::Quad(self.apply(a), self.apply(b), self.apply(c)),
            Segment::Cubic(a, b, c, d) => {
                Segment::Cubic(self.apply(a), self.apply(b), self.apply(c), self.apply(d))
            }
        }
    }
}

struct Reader<'a, 'input> {
    path: &'a Path,
    doc: &'a Document<'input>,
    contours: Vec<Contour>,
    /// Shapes seen so far, to name elements without an id in messages.
    shapes: usize,
}

impl Reader<'_, '_> {
    /// Walks the element tree in document order, with an explicit stack rather than
    /// recursion.
    fn visit(&mut self, root: Node, flip: Affine) -> Result<()> {
        let mut stack = vec![(root, flip)];
        while let Some((node, parent)) = stack.pop() {
            if !node.is_element() || !in_svg_namespace(node) {
                continue;
            }
            let name = node.tag_name().name();
            if SKIPPED.contains(&name) || node.attribute("display").map(str::trim) == Some("none") {
                continue;
            }
            let is_shape = SHAPES.contains(&name);
            if is_shape {
                self.shapes += 1;
            }
            let transform = match node.attribute("transform") {
                Some(text) => {
                    let t = svgtypes::Transform::from_str(text).map_err(|e| {
                        self.parse_error(node, format!("invalid transform \"{text}\": {e}"))
                    })?;
                    parent.then_inner(Affine {
                        a: t.a,
                        b: t.b,
                        c: t.c,
                        d: t.d,
                        e: t.e,
                        f: t.f,
                    })
                }
                None => parent,
            };
            if is_shape {
                for subpath in &self.shape_subpaths(node)? {
                    self.emit(node, transform, subpath)?;
                }
            } else {
                let first = stack.len();
                stack.extend(node.children().map(|child| (child, transform)));
                stack[first..].reverse();
            }
        }
        Ok(())
    }

    /// The subpaths of a shape element in its own coordinates, each as connected segments.
    fn shape_subpaths(&self, node: Node) -> Result<Vec<Vec<Segment>>> {
        match node.tag_name().name() {
            "path" => self.path_subpaths(node),
            "polygon" | "polyline" => {
                let points: Vec<DVec2> = PointsParser::from(node.attribute("points").unwrap_or(""))
                    .map(|(x, y)| DVec2::new(x, y))
                    .collect();
                Ok(vec![
                    points
                        .windows(2)
                        .map(|w| Segment::Line(w[0], w[1]))
                        .collect(),
                ])
            }
            "rect" => {
                let x = self.length(node, "x")?.unwrap_or(0.0);
                let y = self.length(node, "y")?.unwrap_or(0.0);
                let w = self.length(node, "width")?.unwrap_or(0.0);
                let h = self.length(node, "height")?.unwrap_or(0.0);
                // SVG 2: a missing or negative radius takes the other one; both clamp to half
                // the side.
                let positive = |r: Option<f64>| r.filter(|&r| r >= 0.0);
                let rx = positive(self.length(node, "rx")?);
                let ry = positive(self.length(node, "ry")?);
                let (rx, ry) = match (rx, ry) {
                    (Some(rx), Some(ry)) => (rx, ry),
                    (Some(r), None) | (None, Some(r)) => (r, r),
                    (None, None) => (0.0, 0.0),
                };
                if w <= 0.0 || h <= 0.0 {
                    // Not rendered. (NaN goes on, to be reported by the coordinate check.)
                    return Ok(Vec::new());
                }
                Ok(vec![rect(x, y, w, h, rx.min(w / 2.0), ry.min(h / 2.0))])
            }
            "circle" => {
                let cx = self.length(node, "cx")?.unwrap_or(0.0);
                let cy = self.length(node, "cy")?.unwrap_or(0.0);
                let r = self.length(node, "r")?.unwrap_or(0.0);
                Ok(ellipse(cx, cy, r, r).into_iter().collect())
            }
            "ellipse" => {
                let cx = self.length(node, "cx")?.unwrap_or(0.0);
                let cy = self.length(node, "cy")?.unwrap_or(0.0);
                let rx = self.length(node, "rx")?;
                let ry = self.length(node, "ry")?;
                // SVG 2: "auto" (here: missing) takes the other radius.
                let (rx, ry) = match (rx, ry) {
                    (Some(rx), Some(ry)) => (rx, ry),
                    (Some(r), None) | (None, Some(r)) => (r, r),
                    (None, None) => (0.0, 0.0),
                };
                Ok(ellipse(cx, cy, rx, ry).into_iter().collect())
            }
            _ => Ok(Vec::new()),
        }
    }

    fn path_subpaths(&self, node: Node) -> Result<Vec<Vec<Segment>>> {
        let data = node.attribute("d").unwrap_or("");
        let mut subpaths = Vec::new();
        let mut current: Vec<Segment> = Vec::new();
        let mut start = DVec2::ZERO;
        let mut at = DVec2::ZERO;
        for segment in SimplifyingPathParser::from(data) {
            let segment =
                segment.map_err(|e| self.parse_error(node, format!("invalid path data: {e}")))?;
            match segment {
                SimplePathSegment::MoveTo { x, y } => {
                    if !current.is_empty() {
                        subpaths.push(std::mem::take(&mut current));
                    }
                    at = DVec2::new(x, y);
                    start = at;
                }
                SimplePathSegment::LineTo { x, y } => {
                    let to = DVec2::new(x, y);
                    current.push(Segment::Line(at, to));
                    at = to;
                }
                SimplePathSegment::Quadratic { x1, y1, x, y } => {
                    let to = DVec2::new(x, y);
                    current.push(Segment::Quad(at, DVec2::new(x1, y1), to));
                    at = to;
                }
                SimplePathSegment::CurveTo {
                    x1,
                    y1,
                    x2,
                    y2,
                    x,
                    y,
                } => {
                    let to = DVec2::new(x, y);
                    current.push(Segment::Cubic(
                        at,
                        DVec2::new(x1, y1),
                        DVec2::new(x2, y2),
                        to,
                    ));
                    at = to;
                }
                SimplePathSegment::ClosePath => {
                    if !current.is_empty() {
                        subpaths.push(std::mem::take(&mut current));
                    }
                    at = start;
                }
            }
        }
        if !current.is_empty() {
            subpaths.push(current);
        }
        Ok(subpaths)
    }

    /// Maps a subpath to output coordinates, closes and cleans it, and keeps it unless it
    /// encloses nothing.
    fn emit(&mut self, node: Node, transform: Affine, subpath: &[Segment]) -> Result<()> {
        let mapped: Vec<Segment> = subpath.iter().map(|s| transform.apply_segment(s)).collect();
        if !mapped.iter().all(Segment::is_finite) {
            return Err(Error::InvalidInput {
                path: self.path.to_owned(),
                message: format!(
                    "{}: non-finite (NaN or infinite) coordinate",
                    self.describe(node)
                ),
            });
        }
        if let Some(contour) = close_and_clean(&mapped) {
            self.contours.push(contour);
        }
        Ok(())
    }

    /// A length attribute in user units; `None` when absent.
    fn length(&self, node: Node, name: &str) -> Result<Option<f64>> {
        let Some(text) = node.attribute(name) else {
            return Ok(None);
        };
        if text.trim() == "auto" {
            return Ok(None);
        }
        let length = Length::from_str(text).map_err(|e| {
            self.parse_error(node, format!("invalid length {name}=\"{text}\": {e}"))
        })?;
        let scale = match length.unit {
            LengthUnit::None | LengthUnit::Px => 1.0,
            LengthUnit::In => 96.0,
            LengthUnit::Cm => 96.0 / 2.54,
            LengthUnit::Mm => 96.0 / 25.4,
            LengthUnit::Pt => 4.0 / 3.0,
            LengthUnit::Pc => 16.0,
            LengthUnit::Em | LengthUnit::Ex | LengthUnit::Percent => {
                return Err(self.parse_error(
                    node,
                    format!("unsupported relative length {name}=\"{text}\" (use user units)"),
                ));
            }
        };
        Ok(Some(length.number * scale))
    }

    /// `<path id="x">` or `<path> #3`, with its line in the document.
    fn describe(&self, node: Node) -> String {
        let name = node.tag_name().name();
        let line = self.doc.text_pos_at(node.range().start).row;
        match node.attribute("id") {
            Some(id) => format!("<{name} id=\"{id}\"> (line {line})"),
            None if SHAPES.contains(&name) => {
                format!("<{name}> (shape #{}, line {line})", self.shapes)
            }
            None => format!("<{name}> (line {line})"),
        }
    }

    fn parse_error(&self, node: Node, message: String) -> Error {
        Error::Parse {
            path: self.path.to_owned(),
            message: format!("{}: {message}", self.describe(node)),
        }
    }
}

/// The outline of a rectangle, with elliptical corners when `rx` and `ry` are positive.
fn rect(x: f64, y: f64, w: f64, h: f64, rx: f64, ry: f64) -> Vec<Segment> {
    let p = DVec2::new;
    if rx <= 0.0 || ry <= 0.0 {
        let corners = [p(x, y), p(x + w, y), p(x + w, y + h), p(x, y + h)];
        return (0..4)
            .map(|i| Segment::Line(corners[i], corners[(i + 1) % 4]))
            .collect();
    }
    let (kx, ky) = (rx * KAPPA, ry * KAPPA);
    let (x1, x2, y1, y2) = (x + rx, x + w - rx, y + ry, y + h - ry);
    vec![
        Segment::Line(p(x1, y), p(x2, y)),
        Segment::Cubic(p(x2, y), p(x2 + kx, y), p(x + w, y1 - ky), p(x + w, y1)),
        Segment::Line(p(x + w, y1), p(x + w, y2)),
        Segment::Cubic(
            p(x + w, y2),
            p(x + w, y2 + ky),
            p(x2 + kx, y + h),
            p(x2, y + h),
        ),
        Segment::Line(p(x2, y + h), p(x1, y + h)),
        Segment::Cubic(p(x1, y + h), p(x1 - kx, y + h), p(x, y2 + ky), p(x, y2)),
        Segment::Line(p(x, y2), p(x, y1)),
        Segment::Cubic(p(x, y1), p(x, y1 - ky), p(x1 - kx, y), p(x1, y)),
    ]
}

/// An axis-aligned ellipse as four cubic quarter arcs; `None` when a radius is not positive
/// (not rendered). NaN radii go through, to be reported by the coordinate check.
fn ellipse(cx: f64, cy: f64, rx: f64, ry: f64) -> Option<Vec<Segment>> {
    if rx <= 0.0 || ry <= 0.0 {
        return None;
    }
    let c = DVec2::new(cx, cy);
    let (ex, ey) = (DVec2::new(rx, 0.0), DVec2::new(0.0, ry));
    let (kx, ky) = (ex * KAPPA, ey * KAPPA);
    let quarter = |from: DVec2, from_arm: DVec2, to: DVec2, to_arm: DVec2| {
        Segment::Cubic(c + from, c + from + from_arm, c + to + to_arm, c + to)
    };
    Some(vec![
        quarter(ex, ky, ey, kx),
        quarter(ey, -kx, -ex, ky),
        quarter(-ex, -ky, -ey, -kx),
        quarter(-ey, kx, ex, -ky),
    ])
}

fn control_points(s: &Segment) -> impl Iterator<Item = DVec2> {
    let (points, n) = match *s {
        Segment::Line(a, b) => ([a, b, b, b], 2),
        Segment::Quad(a, b, c) => ([a, b, c, c], 3),
        Segment::Cubic(a, b, c, d) => ([a, b, c, d], 4),
    };
    points.into_iter().take(n)
}

fn with_start(s: Segment, p: DVec2) -> Segment {
    match s {
        Segment::Line(_, b) => Segment::Line(p, b),
        Segment::Quad(_, b, c) => Segment::Quad(p, b, c),
        Segment::Cubic(_, b, c, d) => Segment::Cubic(p, b, c, d),
    }
}

fn with_end(s: Segment, p: DVec2) -> Segment {
    match s {
        Segment::Line(a, _) => Segment::Line(a, p),
        Segment::Quad(a, b, _) => Segment::Quad(a, b, p),
        Segment::Cubic(a, b, c, _) => Segment::Cubic(a, b, c, p),
    }
}

/// True when every control point is within `eps` of the start: the segment has no length.
fn is_degenerate(s: &Segment, eps: f64) -> bool {
    let start = s.start();
    control_points(s).all(|p| p.distance(start) <= eps)
}

/// Closes a connected run of finite segments into a contour: drops zero-length segments,
/// snaps a closing gap below the tolerance or bridges it with a line, and returns `None`
/// when the result encloses no area (all control points on one line).
fn close_and_clean(segments: &[Segment]) -> Option<Contour> {
    let first = segments.first()?;
    let (mut lo, mut hi) = (first.start(), first.start());
    for p in segments.iter().flat_map(control_points) {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let eps = (hi - lo).max_element() * REL_EPS;
    let start = first.start();

    let mut out: Vec<Segment> = Vec::with_capacity(segments.len() + 1);
    let mut at = start;
    for &s in segments {
        let s = with_start(s, at);
        if is_degenerate(&s, eps) {
            continue;
        }
        at = s.end();
        out.push(s);
    }
    loop {
        let last = out.last_mut()?;
        let end = last.end();
        if end.distance(start) > eps {
            out.push(Segment::Line(end, start));
            break;
        }
        let snapped = with_end(*last, start);
        if is_degenerate(&snapped, eps) {
            out.pop();
            continue;
        }
        *last = snapped;
        break;
    }

    // Zero area: every control point (hence the whole curve) on the line through the start
    // and the point farthest from it.
    let far = out.iter().flat_map(control_points).max_by(|p, q| {
        p.distance_squared(start)
            .total_cmp(&q.distance_squared(start))
    })?;
    let length = far.distance(start);
    if length <= eps {
        return None;
    }
    let direction = (far - start) / length;
    let flat = out
        .iter()
        .flat_map(control_points)
        .all(|p| direction.perp_dot(p - start).abs() <= eps);
    if flat {
        return None;
    }
    Some(Contour { segments: out })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_str(text: &str) -> Result<Vec<Contour>> {
        read(Path::new("test.svg"), text)
    }

    fn svg(body: &str) -> String {
        format!(r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">{body}</svg>"#)
    }

    fn assert_close(a: &[Contour], b: &[Contour]) {
        assert_eq!(a.len(), b.len(), "{a:?}\n{b:?}");
        for (ca, cb) in a.iter().zip(b) {
            assert_eq!(ca.segments.len(), cb.segments.len(), "{ca:?}\n{cb:?}");
            for (sa, sb) in ca.segments.iter().zip(&cb.segments) {
                assert_eq!(
                    std::mem::discriminant(sa),
                    std::mem::discriminant(sb),
                    "{sa:?} {sb:?}"
                );
                for (p, q) in control_points(sa).zip(control_points(sb)) {
                    assert!(p.distance(q) < 1e-9, "{sa:?} vs {sb:?}");
                }
            }
        }
    }

    fn check_closed(contours: &[Contour]) {
        for c in contours {
            let n = c.segments.len();
            for i in 0..n {
                assert_eq!(
                    c.segments[i].end(),
                    c.segments[(i + 1) % n].start(),
                    "{c:?}"
                );
            }
            assert!(c.segments.iter().all(Segment::is_finite));
        }
    }

    #[test]
    fn relative_and_absolute_paths_agree() {
        let absolute = read_str(&svg(r#"<path d="M 10 10 L 50 10 H 60 V 40
            C 60 50 50 60 40 60 S 20 50 20 40 Q 10 35 15 30 T 10 20
            A 5 5 0 0 1 10 10 Z"/>"#))
        .unwrap();
        let relative = read_str(&svg(r#"<path d="m 10 10 l 40 0 h 10 v 30
            c 0 10 -10 20 -20 20 s -20 -10 -20 -20 q -10 -5 -5 -10 t -5 -10
            a 5 5 0 0 1 0 -10 z"/>"#))
        .unwrap();
        assert_eq!(absolute.len(), 1);
        check_closed(&absolute);
        assert_close(&absolute, &relative);
        // The smooth cubic mirrors the previous control point (60 50 -> mirrored about 40 60).
        let smooth = absolute[0].segments[4];
        assert_eq!(
            smooth,
            Segment::Cubic(
                DVec2::new(40.0, -60.0),
                DVec2::new(30.0, -60.0),
                DVec2::new(20.0, -50.0),
                DVec2::new(20.0, -40.0)
            )
        );
    }

    #[test]
    fn y_is_flipped() {
        let c = read_str(&svg(r#"<polygon points="0,0 10,0 10,20"/>"#)).unwrap();
        assert_eq!(
            c[0].segments,
            vec![
                Segment::Line(DVec2::new(0.0, 0.0), DVec2::new(10.0, 0.0)),
                Segment::Line(DVec2::new(10.0, 0.0), DVec2::new(10.0, -20.0)),
                Segment::Line(DVec2::new(10.0, -20.0), DVec2::new(0.0, 0.0)),
            ]
        );
    }

    #[test]
    fn path_with_hole_gives_two_contours() {
        let c = read_str(&svg(
            r#"<path d="M0 0 H100 V100 H0 Z M25 25 V75 H75 V25 Z" fill-rule="evenodd"/>"#,
        ))
        .unwrap();
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].segments.len(), 4);
        assert_eq!(c[1].segments.len(), 4);
        assert_eq!(c[1].segments[0].start(), DVec2::new(25.0, -25.0));
        check_closed(&c);
    }

    #[test]
    fn implicit_move_after_close_and_relative_move() {
        // After z the current point is the subpath start; m is relative to it.
        let c = read_str(&svg(r#"<path d="m 0 0 h 10 v 10 z m 20 0 h 10 v 10 z"/>"#)).unwrap();
        assert_eq!(c.len(), 2);
        assert_eq!(c[1].segments[0].start(), DVec2::new(20.0, 0.0));
        check_closed(&c);
    }

    #[test]
    fn curves_are_kept() {
        let c = read_str(&svg(
            r#"<path d="M0 0 Q 50 50 100 0 C 100 -20 50 -40 0 -20 A 10 10 0 0 1 0 0 Z"/>"#,
        ))
        .unwrap();
        assert_eq!(c.len(), 1);
        let s = &c[0].segments;
        assert!(matches!(s[0], Segment::Quad(..)));
        assert!(matches!(s[1], Segment::Cubic(..)));
        // The half turn of the arc becomes at least two cubics, on the circle.
        let arcs = &s[2..];
        assert!(arcs.len() >= 2, "{s:?}");
        let center = DVec2::new(0.0, 10.0);
        for a in arcs {
            assert!(matches!(a, Segment::Cubic(..)));
            for t in [0.0, 0.25, 0.5, 0.75, 1.0] {
                let r = a.eval(t).distance(center);
                assert!((r - 10.0).abs() < 0.01, "{r}");
            }
        }
        check_closed(&c);
    }

    #[test]
    fn open_subpath_is_closed_with_a_line() {
        let c = read_str(&svg(r#"<path d="M0 0 L10 0 Q 10 10 0 10"/>"#)).unwrap();
        assert_eq!(c[0].segments.len(), 3);
        assert_eq!(
            c[0].segments[2],
            Segment::Line(DVec2::new(0.0, -10.0), DVec2::ZERO)
        );
        // Closed by the last point: no extra line, and zero-length pieces vanish.
        let c = read_str(&svg(r#"<path d="M0 0 L10 0 L10 0 L10 10 L0 0"/>"#)).unwrap();
        assert_eq!(c[0].segments.len(), 3);
        check_closed(&c);
    }

    #[test]
    fn degenerate_subpaths_are_dropped() {
        let c = read_str(&svg(
            r#"<path d="M0 0 L10 0 Z M5 5 Z M1 1 L1 1 M0 0 L5 5 L10 10 Z"/><polyline points="3 3"/>"#,
        ))
        .unwrap();
        assert!(c.is_empty(), "{c:?}");
        assert!(read_str(&svg("")).unwrap().is_empty());
    }

    #[test]
    fn transforms_compose_with_ancestors() {
        let c = read_str(&svg(
            r#"<g transform="translate(100 0)"><g transform="scale(2)">
            <rect x="1" y="2" width="3" height="4" transform="rotate(90)"/></g></g>"#,
        ))
        .unwrap();
        // rotate(90): (x, y) -> (-y, x); scale 2; translate 100; flip y.
        let first = c[0].segments[0];
        assert!(
            first.start().distance(DVec2::new(96.0, -2.0)) < 1e-12,
            "{first:?}"
        );
        assert!(
            first.end().distance(DVec2::new(96.0, -8.0)) < 1e-12,
            "{first:?}"
        );
        let m = read_str(&svg(
            r#"<polygon points="0 0 1 0 0 1" transform="matrix(1 0 1 1 5 0) skewX(0)"/>"#,
        ))
        .unwrap();
        assert_eq!(m[0].segments[2].start(), DVec2::new(6.0, -1.0));
    }

    #[test]
    fn basic_shapes() {
        let c = read_str(&svg(
            r#"<circle cx="10" cy="10" r="5"/><ellipse cx="0" cy="0" rx="4" ry="2"/>
            <rect width="10" height="10" rx="2"/><rect width="0" height="10"/><circle r="0"/>
            <polyline points="0 0 1 0 1 1"/>"#,
        ))
        .unwrap();
        assert_eq!(c.len(), 4);
        assert_eq!(c[0].segments.len(), 4);
        for t in [0.0, 0.3, 0.5] {
            let r = c[0].segments[1].eval(t).distance(DVec2::new(10.0, -10.0));
            assert!((r - 5.0).abs() < 0.01);
        }
        assert_eq!(c[2].segments.len(), 8);
        assert_eq!(c[3].segments.len(), 3);
        check_closed(&c);
    }

    #[test]
    fn hidden_content_is_skipped() {
        let c = read_str(&svg(r#"<defs><rect width="1" height="1"/></defs>
            <clipPath><circle r="3"/></clipPath><mask><path d="M0 0 H1 V1 Z"/></mask>
            <symbol><circle r="2"/></symbol><g display="none"><circle r="1"/></g>"#))
        .unwrap();
        assert!(c.is_empty());
    }

    #[test]
    fn document_order_and_deep_nesting() {
        let depth = 20_000;
        let text = format!(
            "<svg>{}<rect width='1' height='1'/>{}<rect x='5' width='1' height='1'/></svg>",
            "<g>".repeat(depth),
            "</g>".repeat(depth)
        );
        // Refused before the (recursive) XML parser could overflow the stack.
        let e = read_str(&text).unwrap_err();
        assert!(e.to_string().contains("nested more than"), "{e}");

        let depth = MAX_DEPTH - 1;
        let text = format!(
            "<svg><!-- <g> <g> --><![CDATA[<g>]]>{}<rect width='1' height='1' id='>'/>{}\
             <rect x='5' width='1' height='1'/></svg>",
            "<g a=\"/>\">".repeat(depth),
            "</g>".repeat(depth)
        );
        assert_eq!(nesting_depth(&text), MAX_DEPTH);
        let c = read_str(&text).unwrap();
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].segments[0].start(), DVec2::ZERO);
        let doctype = "<!DOCTYPE svg [<!ENTITY a \"<b>\">]><svg><g></g></svg>";
        assert_eq!(nesting_depth(doctype), 2);
    }

    #[test]
    fn editor_markup_is_ignored() {
        let text = r#"<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"
     xmlns:sodipodi="http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd" width="210mm" height="297mm">
  <sodipodi:namedview id="base"><inkscape:grid type="xygrid"/></sodipodi:namedview>
  <metadata><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#"/></metadata>
  <title>drawing</title>
  <g inkscape:label="Layer 1" inkscape:groupmode="layer" style="fill:none;stroke:#000">
    <path sodipodi:type="star" d="m 10,10 40,0 0,40 z"/>
    <text x="0" y="0">label</text>
  </g>
</svg>"#;
        let c = read_str(text).unwrap();
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].segments.len(), 3);
    }

    #[test]
    fn doctype_and_no_namespace_are_accepted() {
        let text = r#"<?xml version="1.0"?>
<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN" "http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd">
<svg><rect width="1" height="1"/></svg>"#;
        assert_eq!(read_str(text).unwrap().len(), 1);
    }

    #[test]
    fn broken_xml_is_a_parse_error() {
        let e = read_str("<svg><path d='M0 0'></svg>").unwrap_err();
        assert!(
            matches!(&e, Error::Parse { message, .. } if message.starts_with("not valid XML")),
            "{e}"
        );
        let e = read_str("hello").unwrap_err();
        assert!(matches!(e, Error::Parse { .. }));
        let e = read_str("<html><body/></html>").unwrap_err();
        assert!(e.to_string().contains("not an SVG document"), "{e}");
    }

    #[test]
    fn bad_path_data_names_the_element() {
        let e = read_str(&svg(r#"<path id="wing" d="M 0 0 L 10 X"/>"#)).unwrap_err();
        assert!(
            matches!(&e, Error::Parse { message, .. } if message.contains("wing")),
            "{e}"
        );
        let e = read_str(&svg("<path d=\"M0 0 H 1 V 1 Z\"/>\n<path d=\"L 3 3\"/>")).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("shape #2") && text.contains("line 2"),
            "{text}"
        );
        let e = read_str(&svg(r#"<g transform="rotate(x)"/>"#)).unwrap_err();
        assert!(matches!(e, Error::Parse { .. }));
    }

    #[test]
    fn non_finite_coordinates_are_invalid_input() {
        // svgtypes rejects numbers that overflow f64 as invalid path data.
        let e = read_str(&svg(r#"<path id="big" d="M 0 0 L 1e400 0 L 0 1 Z"/>"#)).unwrap_err();
        assert!(
            matches!(&e, Error::Parse { message, .. } if message.contains("big")),
            "{e}"
        );
        // Finite numbers that overflow once transformed.
        let e = read_str(&svg(
            r#"<polygon id="p" points="0 0 1 0 0 1" transform="scale(1e300) scale(1e300)"/>"#,
        ))
        .unwrap_err();
        assert!(
            matches!(&e, Error::InvalidInput { message, .. } if message.contains("\"p\"")),
            "{e}"
        );
        let e = read_str(&svg(r#"<circle r="1e308" transform="scale(10)"/>"#)).unwrap_err();
        assert!(matches!(e, Error::InvalidInput { .. }), "{e}");
    }
}
