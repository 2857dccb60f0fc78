//! SVG pictures: the angle histogram of a mesh (1° bins, the target range shaded, like the
//! paper's Figs. 16 and 20) and a 2D mesh with its regions coloured and its boundary drawn.
//!
//! The SVG is written by hand: plotters lays out text only with its `ttf` feature (font-kit,
//! which needs fontconfig and system fonts) or with a font file registered at run time, and
//! these pictures need a few labels, rectangles and polygons only.

use std::io::{self, Write};

use glam::DVec3;

use crate::mesh::TriMesh;

/// Fill colours of cell tags 1, 2, … (cycled).
const REGION_COLOURS: [&str; 6] = [
    "#9ecae1", "#fdd0a2", "#a1d99b", "#dadaeb", "#fcbba1", "#d9d9d9",
];
/// Stroke colours of boundary tags 1, 2, … (cycled).
const BOUNDARY_COLOURS: [&str; 4] = ["#08306b", "#a63603", "#006d2c", "#54278f"];

/// Writes the histogram `counts` (bin k = [k°, k+1°)) as an SVG bar chart: one `<rect
/// class="bar">` per non-empty bin, the range `target` (degrees) shaded, `label` as title.
pub fn histogram_svg(
    w: &mut dyn Write,
    counts: &[u64],
    target: (f64, f64),
    label: &str,
) -> io::Result<()> {
    let (width, height) = (720.0, 360.0);
    let (left, right, top, bottom) = (60.0, 20.0, 30.0, 40.0);
    let plot_w = width - left - right;
    let plot_h = height - top - bottom;
    let bins = counts.len().max(1) as f64;
    let peak = counts.iter().copied().max().unwrap_or(0).max(1) as f64;
    let x = |deg: f64| left + deg / bins * plot_w;
    let y = |count: f64| top + plot_h * (1.0 - count / peak);
    writeln!(
        w,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" \
         viewBox=\"0 0 {width} {height}\" font-family=\"sans-serif\" font-size=\"12\">"
    )?;
    writeln!(
        w,
        "<rect width=\"{width}\" height=\"{height}\" fill=\"white\"/>\n\
         <text x=\"{}\" y=\"18\" text-anchor=\"middle\">{}</text>",
        width / 2.0,
        escape(label)
    )?;
    writeln!(
        w,
        "<rect class=\"target\" x=\"{:.2}\" y=\"{top}\" width=\"{:.2}\" height=\"{plot_h}\" \
         fill=\"#e5f5e0\"/>",
        x(target.0),
        x(target.1) - x(target.0)
    )?;
    for (k, &count) in counts.iter().enumerate() {
        if count == 0 {
            continue;
        }
        let (x0, y0) = (x(k as f64), y(count as f64));
        writeln!(
            w,
            "<rect class=\"bar\" x=\"{x0:.2}\" y=\"{y0:.2}\" width=\"{:.2}\" height=\"{:.2}\" \
             fill=\"#3182bd\"><title>{k}°: {count}</title></rect>",
            plot_w / bins,
            top + plot_h - y0
        )?;
    }
    for deg in [target.0, target.1] {
        writeln!(
            w,
            "<line class=\"target-edge\" x1=\"{0:.2}\" x2=\"{0:.2}\" y1=\"{top}\" y2=\"{1}\" \
             stroke=\"#31a354\" stroke-dasharray=\"4 3\"/>\n\
             <text x=\"{0:.2}\" y=\"{2}\" text-anchor=\"middle\" fill=\"#31a354\">{deg:.2}°</text>",
            x(deg),
            top + plot_h,
            top - 4.0
        )?;
    }
    // Axes with ticks every 30°, and the peak count.
    writeln!(
        w,
        "<path d=\"M{left} {top} V{0} H{1}\" fill=\"none\" stroke=\"black\"/>",
        top + plot_h,
        left + plot_w
    )?;
    for deg in (0..=counts.len()).step_by(30) {
        writeln!(
            w,
            "<line x1=\"{0:.2}\" x2=\"{0:.2}\" y1=\"{1}\" y2=\"{2}\" stroke=\"black\"/>\
             <text x=\"{0:.2}\" y=\"{3}\" text-anchor=\"middle\">{deg}°</text>",
            x(deg as f64),
            top + plot_h,
            top + plot_h + 5.0,
            top + plot_h + 18.0
        )?;
    }
    writeln!(
        w,
        "<text x=\"{0}\" y=\"{1}\" text-anchor=\"end\">{peak}</text>\n\
         <text x=\"{0}\" y=\"{2}\" text-anchor=\"end\">0</text>",
        left - 6.0,
        top + 4.0,
        top + plot_h
    )?;
    writeln!(w, "</svg>")
}

/// Writes a triangle mesh as SVG: one `<polygon class="tri">` per triangle, filled by cell
/// tag, and one `<path class="boundary">` per boundary group over its facets. `label` is the
/// title.
pub fn mesh_svg(w: &mut dyn Write, mesh: &TriMesh, label: &str) -> io::Result<()> {
    let (lo, hi) = mesh
        .vertices
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let size = 800.0;
    let margin = 20.0;
    let extent = (hi - lo).max_element();
    let scale = if extent > 0.0 && extent.is_finite() {
        (size - 2.0 * margin) / extent
    } else {
        1.0
    };
    let (width, height) = (
        2.0 * margin + (hi.x - lo.x).max(0.0) * scale,
        2.0 * margin + 20.0 + (hi.y - lo.y).max(0.0) * scale,
    );
    let point = |v: u32| {
        let p = mesh.vertices[v as usize];
        (
            margin + (p.x - lo.x) * scale,
            height - margin - (p.y - lo.y) * scale,
        )
    };
    let stroke = (0.5f64).min(200.0 / (mesh.elements.len() as f64).sqrt().max(1.0));
    writeln!(
        w,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" \
         viewBox=\"0 0 {width:.2} {height:.2}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{margin}\" y=\"16\">{}</text>",
        escape(label)
    )?;
    let groups = mesh.cell_groups();
    for (tag, name) in &groups {
        let colour = REGION_COLOURS[(*tag as usize).saturating_sub(1) % REGION_COLOURS.len()];
        writeln!(
            w,
            "<g class=\"region\" data-name=\"{}\" fill=\"{colour}\" stroke=\"#525252\" \
             stroke-width=\"{stroke:.3}\" stroke-linejoin=\"round\">",
            escape(name)
        )?;
        for (element, t) in mesh.elements.iter().zip(mesh.cell_tags()) {
            if t != *tag {
                continue;
            }
            let [a, b, c] = element.map(point);
            writeln!(
                w,
                "<polygon class=\"tri\" points=\"{:.2},{:.2} {:.2},{:.2} {:.2},{:.2}\"/>",
                a.0, a.1, b.0, b.1, c.0, c.1
            )?;
        }
        writeln!(w, "</g>")?;
    }
    for (tag, name) in mesh.boundary_groups() {
        let colour = BOUNDARY_COLOURS[(tag as usize).saturating_sub(1) % BOUNDARY_COLOURS.len()];
        write!(
            w,
            "<path class=\"boundary\" data-name=\"{}\" fill=\"none\" stroke=\"{colour}\" \
             stroke-width=\"{:.3}\" stroke-linecap=\"round\" d=\"",
            escape(&name),
            (stroke * 4.0).max(1.0)
        )?;
        for (facet, t) in mesh.facets() {
            if t == tag {
                let (a, b) = (point(facet[0]), point(facet[1]));
                write!(w, "M{:.2} {:.2}L{:.2} {:.2}", a.0, a.1, b.0, b.1)?;
            }
        }
        writeln!(w, "\"/>")?;
    }
    writeln!(w, "</svg>")
}

/// `text` with the XML special characters escaped.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{BoundaryFacets, Region};

    fn parse(bytes: &[u8]) -> roxmltree::Document<'_> {
        roxmltree::Document::parse(std::str::from_utf8(bytes).unwrap()).unwrap()
    }

    fn count(doc: &roxmltree::Document, tag: &str, class: &str) -> usize {
        doc.descendants()
            .filter(|n| n.has_tag_name(tag) && n.attribute("class") == Some(class))
            .count()
    }

    #[test]
    fn histogram_has_a_bar_per_filled_bin() {
        let mut counts = vec![0u64; 180];
        counts[30] = 5;
        counts[60] = 10;
        counts[179] = 1;
        let mut out = Vec::new();
        histogram_svg(&mut out, &counts, (19.47, 141.06), "angles <&>").unwrap();
        let doc = parse(&out);
        assert_eq!(count(&doc, "rect", "bar"), 3);
        assert_eq!(count(&doc, "rect", "target"), 1);
        let tallest = doc
            .descendants()
            .filter(|n| n.attribute("class") == Some("bar"))
            .map(|n| n.attribute("height").unwrap().parse::<f64>().unwrap())
            .fold(0.0, f64::max);
        assert!((tallest - 290.0).abs() < 0.01, "{tallest}");
    }

    #[test]
    fn mesh_has_a_polygon_per_triangle() {
        let mesh = TriMesh {
            vertices: vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y],
            elements: vec![[0, 1, 2], [0, 2, 3]],
            regions: vec![Region::Interior, Region::Exterior],
            boundary: BoundaryFacets {
                indices: vec![0, 2, 0, 1],
                tags: vec![1, 2],
                names: BoundaryFacets::names_for(1),
            },
            materials: None,
        };
        let mut out = Vec::new();
        mesh_svg(&mut out, &mesh, "two").unwrap();
        let doc = parse(&out);
        assert_eq!(count(&doc, "polygon", "tri"), 2);
        assert_eq!(count(&doc, "g", "region"), 2);
        assert_eq!(count(&doc, "path", "boundary"), 2);
        // y points up: vertex (0, 1) is drawn above vertex (0, 0).
        let first = doc
            .descendants()
            .find(|n| n.attribute("class") == Some("tri"))
            .unwrap();
        let ys: Vec<f64> = first
            .attribute("points")
            .unwrap()
            .split([' ', ','])
            .skip(1)
            .step_by(2)
            .map(|v| v.parse().unwrap())
            .collect();
        assert!(ys[2] < ys[0]);
    }
}
