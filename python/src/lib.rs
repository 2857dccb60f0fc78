//! The native part of the `dcmesh` Python package: numpy arrays in, numpy arrays and a JSON
//! report out. `python/dcmesh/__init__.py` converts array-likes and wraps the results.

use dcmesh::glam::{DVec2, DVec3};
use dcmesh::io::{AnyMesh, MeshData};
use dcmesh::{Contour, Error, MeshResult, Options, RegionSelection};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Points, cells, region tags, boundary facets, their tags, and the report as JSON.
type Arrays<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    String,
);

/// The CLI's message without the `dcmesh: error: FILE:` prefix: arrays have no file name.
fn value_error(error: Error) -> PyErr {
    let message = match error {
        Error::Geometry(message) => message,
        other => other.to_string(),
    };
    PyValueError::new_err(message)
}

fn option_error(message: String) -> PyErr {
    value_error(Error::Options(message))
}

/// The keyword options, named like the CLI's flags, applied in the CLI's order over `base`.
fn options(
    kwargs: Option<&Bound<'_, PyDict>>,
    mut options: Options,
    dimension: usize,
) -> PyResult<Options> {
    let Some(kwargs) = kwargs else {
        return Ok(options);
    };
    let kwargs = kwargs.copy()?;
    fn take<'py, T: for<'a> FromPyObject<'a, 'py>>(
        kwargs: &Bound<'py, PyDict>,
        name: &str,
        kind: &str,
    ) -> PyResult<Option<T>> {
        let Some(value) = kwargs.get_item(name)? else {
            return Ok(None);
        };
        kwargs.del_item(name)?;
        value
            .extract()
            .map(Some)
            .map_err(|_| option_error(format!("{name} must be {kind}, not {value}")))
    }
    if let Some(region) = take::<String>(&kwargs, "region", "a string")? {
        options.region = region.parse::<RegionSelection>().map_err(option_error)?;
    }
    if let Some(level) = take::<u8>(&kwargs, "max_level", "an integer from 0 to 255")? {
        options.set_max_level(level);
    }
    if let Some(level) = take(&kwargs, "min_level", "an integer from 0 to 255")? {
        options.min_level = level;
    }
    if let Some(tolerance) = take(&kwargs, "tolerance", "a number")? {
        options.tolerance = tolerance;
    }
    if let Some(threads) = take(&kwargs, "threads", "a non-negative integer")? {
        options.threads = threads;
    }
    if let Some(off) = take::<bool>(&kwargs, "no_quality", "True or False")? {
        options.quality = !off;
    }
    if let Some(off) = take::<bool>(&kwargs, "no_extra_minimizers", "True or False")? {
        options.extra_minimizers = !off;
    }
    if let Some(off) = take::<bool>(&kwargs, "no_repair", "True or False")? {
        options.repair = !off;
    }
    if let Some(regions) = take::<String>(&kwargs, "regions", "a string")? {
        options.regions = regions.parse().map_err(option_error)?;
    }
    if let Some(inside) = take::<String>(&kwargs, "inside", "a string")? {
        options.inside = inside.parse().map_err(option_error)?;
    }
    if let Some(fill) = take::<String>(&kwargs, "fill", "a string")? {
        options.fill = fill.parse().map_err(option_error)?;
    }
    if let Some(n) = take(&kwargs, "max_elements", "a positive integer")? {
        options.max_elements = n;
    }
    if let Some(h) = take(&kwargs, "max_size", "a number")? {
        options.max_size = Some(h);
    }
    if let Some(h) = take(&kwargs, "min_size", "a number")? {
        options.min_size = Some(h);
    }
    if let Some(values) = take::<Vec<f64>>(&kwargs, "box", "a sequence of numbers")? {
        options
            .set_bbox(&values, dimension)
            .map_err(|e| option_error(format!("box {e}")))?;
    }
    if let Some((name, _)) = kwargs.iter().next() {
        return Err(option_error(format!(
            "unknown option '{name}' (expected region, regions, max_level, min_level, tolerance, \
             max_size, min_size, box, threads, inside, fill, max_elements, no_quality, \
             no_extra_minimizers or no_repair)"
        )));
    }
    options.validate().map_err(value_error)?;
    Ok(options)
}

/// The rows of an `(n, k)` array for one of the allowed widths `k`, as a flat slice.
fn rows<'a, T: numpy::Element>(
    array: &'a PyReadonlyArray2<'_, T>,
    what: &str,
    widths: &[usize],
) -> PyResult<(&'a [T], usize)> {
    let shape = array.shape();
    if !widths.contains(&shape[1]) {
        let widths: Vec<String> = widths.iter().map(|w| format!("(n, {w})")).collect();
        return Err(PyValueError::new_err(format!(
            "{what} must be an array of shape {}, not ({}, {})",
            widths.join(" or "),
            shape[0],
            shape[1]
        )));
    }
    let flat = array
        .as_slice()
        .map_err(|_| PyValueError::new_err(format!("{what} must be a contiguous array")))?;
    Ok((flat, shape[1]))
}

/// Vertex indices as `u32`, refusing negative and too large ones with the surface check's words.
fn indices(flat: &[i64], width: usize, vertices: usize, what: &str) -> PyResult<Vec<u32>> {
    flat.iter()
        .enumerate()
        .map(|(i, &v)| {
            u32::try_from(v)
                .ok()
                .filter(|&v| (v as usize) < vertices)
                .ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "{what} {} refers to vertex {v}, but there are only {vertices} vertices",
                        i / width
                    ))
                })
        })
        .collect()
}

/// The arrays and report of a meshing run, refused like the CLI when empty or invalid.
fn arrays<'py, const N: usize>(
    py: Python<'py>,
    result: MeshResult<N>,
    options: &Options,
    dim: usize,
) -> PyResult<Arrays<'py>> {
    if result.mesh.is_empty() {
        let region = serde_json::to_value(options.region).expect("regions serialize");
        return Err(PyValueError::new_err(format!(
            "the {} region has no elements",
            region.as_str().unwrap_or("selected")
        )));
    }
    let report = result.report();
    if !report.valid {
        return Err(value_error(Error::InvalidMesh(report.problems)));
    }
    let mut report = serde_json::to_value(&report).expect("reports serialize");
    report["options"] = serde_json::to_value(options).expect("options serialize");
    let mesh = result.mesh;
    let points: Vec<f64> = if dim == 3 {
        mesh.coords().to_vec()
    } else {
        mesh.vertices.iter().flat_map(|p| [p.x, p.y]).collect()
    };
    let n = mesh.vertices.len();
    let m = mesh.elements.len();
    let points = PyArray1::from_vec(py, points).reshape([n, dim])?;
    let cells = PyArray1::from_slice(py, mesh.indices()).reshape([m, N])?;
    let tags = PyArray1::from_vec(py, mesh.cell_tags().collect::<Vec<u32>>());
    let boundary = mesh.boundary;
    let k = boundary.tags.len();
    let facets = PyArray1::from_vec(py, boundary.indices).reshape([k, N - 1])?;
    let facet_tags = PyArray1::from_vec(py, boundary.tags);
    Ok((
        points.into_any(),
        cells.into_any(),
        tags.into_any(),
        facets.into_any(),
        facet_tags.into_any(),
        report.to_string(),
    ))
}

/// Meshes closed polygons, each an `(n, 2)` float64 array.
#[pyfunction]
#[pyo3(signature = (contours, **kwargs))]
fn tri<'py>(
    py: Python<'py>,
    contours: Vec<PyReadonlyArray2<'py, f64>>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Arrays<'py>> {
    let options = options(kwargs, Options::tri(), 2)?;
    let contours = contours
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let (flat, _) = rows(c, &format!("contour {i}"), &[2])?;
            let points: Vec<DVec2> = flat
                .chunks_exact(2)
                .map(|p| DVec2::new(p[0], p[1]))
                .collect();
            Ok(Contour::polygon(&points))
        })
        .collect::<PyResult<Vec<Contour>>>()?;
    let result = py
        .detach(|| dcmesh::tri::mesh_contours_unchecked(&contours, &options))
        .map_err(value_error)?;
    arrays(py, result, &options, 2)
}

/// Meshes a closed triangle surface: `(n, 3)` float64 vertices, `(m, 3)` int64 faces.
#[pyfunction]
#[pyo3(signature = (vertices, faces, **kwargs))]
fn tet<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'py, f64>,
    faces: PyReadonlyArray2<'py, i64>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Arrays<'py>> {
    let options = options(kwargs, Options::tet(), 3)?;
    let (coords, _) = rows(&vertices, "vertices", &[3])?;
    let vertices: Vec<DVec3> = coords.chunks_exact(3).map(DVec3::from_slice).collect();
    let (faces, _) = rows(&faces, "faces", &[3])?;
    let faces = indices(faces, 3, vertices.len(), "triangle")?;
    let triangles: Vec<[u32; 3]> = faces.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    let surface = dcmesh::geometry::surface::Surface::new(vertices, triangles);
    let result = py
        .detach(|| dcmesh::tet::mesh_surface_unchecked(surface, &options))
        .map_err(value_error)?;
    arrays(py, result, &options, 3)
}

/// The report of any triangle or tet mesh, as `dcmesh check` gives it: `(n, 2|3)` float64
/// points, `(m, 3|4)` int64 cells, optional `(m,)` int64 tags (1 interior, 2 exterior).
#[pyfunction]
#[pyo3(signature = (points, cells, tags=None))]
fn check(
    py: Python<'_>,
    points: PyReadonlyArray2<'_, f64>,
    cells: PyReadonlyArray2<'_, i64>,
    tags: Option<PyReadonlyArray1<'_, i64>>,
) -> PyResult<String> {
    let (coords, dim) = rows(&points, "points", &[2, 3])?;
    let points: Vec<DVec3> = coords
        .chunks_exact(dim)
        .map(|p| DVec3::new(p[0], p[1], if dim == 3 { p[2] } else { 0.0 }))
        .collect();
    let (flat, width) = rows(&cells, "cells", &[3, 4])?;
    let nodes = indices(flat, width, points.len(), "cell")?;
    let count = nodes.len() / width;
    let tags: Vec<u32> = match &tags {
        None => vec![1; count],
        Some(tags) => {
            let tags = tags
                .as_slice()
                .map_err(|_| PyValueError::new_err("tags must be a contiguous array"))?;
            if tags.len() != count {
                return Err(PyValueError::new_err(format!(
                    "tags must have one value per cell: {} tags for {count} cells",
                    tags.len()
                )));
            }
            tags.iter()
                .map(|&t| u32::try_from(t).unwrap_or(0))
                .collect()
        }
    };
    let mut data = MeshData {
        points,
        ..MeshData::default()
    };
    data.push(width, &nodes, &tags);
    let report = py
        .detach(|| {
            data.into_mesh().map(|mesh| match mesh {
                AnyMesh::Tri(mesh) => dcmesh::Report::of_mesh(&mesh),
                AnyMesh::Tet(mesh) => dcmesh::Report::of_mesh(&mesh),
            })
        })
        .map_err(PyValueError::new_err)?;
    Ok(serde_json::to_string(&report).expect("reports serialize"))
}

/// The extension module.
#[pymodule]
fn _dcmesh(module: &Bound<'_, PyModule>) -> PyResult<()> {
    module.add_function(wrap_pyfunction!(tri, module)?)?;
    module.add_function(wrap_pyfunction!(tet, module)?)?;
    module.add_function(wrap_pyfunction!(check, module)?)?;
    module.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
