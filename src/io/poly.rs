//! Triangle's `.poly` as a 2D input: its points and segments, joined into closed loops.
//! Holes and regional attributes are not needed: inside and outside follow the even-odd rule
//! of nesting, as for every other 2D input.

use glam::DVec2;

use super::cells::Cursor;
use super::node::{point_index, read_points, without_comments};
use crate::geometry::contour::Contour;

/// Reads the loops of a `.poly` file. Every point used by a segment must have exactly two.
pub fn read(bytes: &[u8]) -> Result<Vec<Contour>, String> {
    let bytes = without_comments(bytes);
    let mut c = Cursor::new(&bytes);
    let nodes = read_points(&mut c, bytes.len())?;
    if nodes.points.is_empty() {
        return Err(c.error("the points are in a separate .node file, which is not supported"));
    }
    let n = c.count("the number of segments", bytes.len())?;
    let markers = c.count("the number of segment markers", 1)?;
    let mut next: Vec<Vec<u32>> = vec![Vec::new(); nodes.points.len()];
    for _ in 0..n {
        c.parse::<u64>("a segment number")?;
        let a = point_index(c.parse("a segment end")?, &nodes, &c)?;
        let b = point_index(c.parse("a segment end")?, &nodes, &c)?;
        for _ in 0..markers {
            c.parse::<i64>("a segment marker")?;
        }
        if a == b {
            return Err(c.error(format!("segment from point {a} to itself")));
        }
        next[a as usize].push(b);
        next[b as usize].push(a);
    }
    if let Some((v, ends)) = next
        .iter()
        .enumerate()
        .find(|(_, ends)| !ends.is_empty() && ends.len() != 2)
    {
        return Err(format!(
            "point {} has {} segments: the segments do not form closed loops",
            v as u64 + nodes.first,
            ends.len()
        ));
    }
    let mut done = vec![false; nodes.points.len()];
    let mut loops = Vec::new();
    for start in 0..nodes.points.len() {
        if done[start] || next[start].is_empty() {
            continue;
        }
        let mut points: Vec<DVec2> = Vec::new();
        let (mut previous, mut at) = (u32::MAX, start as u32);
        while !done[at as usize] {
            done[at as usize] = true;
            points.push(nodes.points[at as usize].truncate());
            let ends = &next[at as usize];
            let to = if ends[0] != previous {
                ends[0]
            } else {
                ends[1]
            };
            previous = at;
            at = to;
        }
        loops.push(Contour::polygon(&points));
    }
    Ok(loops)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joins_segments_into_loops() {
        let text = b"# square with a square hole\n8 2 0 0\n1 0 0\n2 4 0\n3 4 4\n4 0 4\n\
                     5 1 1\n6 2 1\n7 2 2\n8 1 2\n8 0\n1 1 2\n2 3 2\n3 3 4\n4 4 1\n\
                     5 5 6\n6 6 7\n7 7 8\n8 8 5\n1\n1 1.5 1.5\n";
        let loops = read(text).unwrap();
        assert_eq!(loops.len(), 2);
        assert_eq!(loops[0].segments.len(), 4);
        assert_eq!(loops[1].segments.len(), 4);
        for (text, expected) in [
            (
                &b"3 2 0 0\n1 0 0\n2 1 0\n3 0 1\n2 0\n1 1 2\n2 2 3\n"[..],
                "point 1 has 1",
            ),
            (b"0 2 0 0\n0 0\n", "separate .node"),
            (b"2 2 0 0\n1 0 0\n2 1 0\n1 0\n1 1 1\n", "to itself"),
            (
                b"2 2 0 0\n1 0 0\n2 1 0\n1 0\n1 1 7\n",
                "point 7 does not exist",
            ),
        ] {
            let error = read(text).unwrap_err();
            assert!(error.contains(expected), "{expected}: {error}");
        }
    }
}
