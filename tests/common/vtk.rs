//! A reader of the legacy binary VTK files dicurve writes (`field.vtk`), written from the file
//! format's description and independent of the writer: text header lines, `DATASET
//! STRUCTURED_GRID`, `DIMENSIONS nx ny 1`, `POINTS n double`, then `POINT_DATA n` with
//! `SCALARS name double|int 1` + `LOOKUP_TABLE default` and `VECTORS name double`, each array
//! big-endian and followed by a newline. Anything else in the file is a test failure.

#![allow(dead_code)]

use std::collections::BTreeMap;

/// What a structured-grid file holds.
pub struct VtkGrid {
    /// `DIMENSIONS` (nx, ny).
    pub dims: (usize, usize),
    /// Points as (x, y, z).
    pub points: Vec<[f64; 3]>,
    /// Scalars by name (ints as f64).
    pub scalars: BTreeMap<String, Vec<f64>>,
    /// Vectors by name.
    pub vectors: BTreeMap<String, Vec<[f64; 3]>>,
}

fn line(b: &[u8], pos: &mut usize) -> Option<String> {
    if *pos >= b.len() {
        return None;
    }
    let end = *pos
        + b[*pos..]
            .iter()
            .position(|&c| c == b'\n')
            .expect("a line end");
    let l = String::from_utf8(b[*pos..end].to_vec()).expect("a text line");
    *pos = end + 1;
    Some(l)
}

fn array(b: &[u8], pos: &mut usize, count: usize, size: usize) -> Vec<u64> {
    let v = (0..count)
        .map(|i| {
            b[*pos + i * size..*pos + (i + 1) * size]
                .iter()
                .fold(0u64, |a, &x| (a << 8) | u64::from(x))
        })
        .collect();
    *pos += count * size;
    assert_eq!(b[*pos], b'\n', "array not followed by a newline");
    *pos += 1;
    v
}

fn doubles(v: Vec<u64>) -> Vec<f64> {
    v.into_iter().map(f64::from_bits).collect()
}

fn triples(v: Vec<f64>) -> Vec<[f64; 3]> {
    v.chunks(3).map(|c| [c[0], c[1], c[2]]).collect()
}

/// Parses `bytes`; panics (a test failure) on anything it does not expect.
pub fn read_structured_grid(bytes: &[u8]) -> VtkGrid {
    let mut pos = 0;
    assert_eq!(
        line(bytes, &mut pos).as_deref(),
        Some("# vtk DataFile Version 3.0")
    );
    line(bytes, &mut pos).expect("a title line");
    assert_eq!(line(bytes, &mut pos).as_deref(), Some("BINARY"));
    assert_eq!(
        line(bytes, &mut pos).as_deref(),
        Some("DATASET STRUCTURED_GRID")
    );
    let d = line(bytes, &mut pos).expect("DIMENSIONS");
    let t: Vec<&str> = d.split(' ').collect();
    assert_eq!((t[0], t[3]), ("DIMENSIONS", "1"), "{d}");
    let dims: (usize, usize) = (t[1].parse().unwrap(), t[2].parse().unwrap());
    let n = dims.0 * dims.1;
    assert_eq!(line(bytes, &mut pos), Some(format!("POINTS {n} double")));
    let points = triples(doubles(array(bytes, &mut pos, 3 * n, 8)));
    assert_eq!(line(bytes, &mut pos), Some(format!("POINT_DATA {n}")));
    let (mut scalars, mut vectors) = (BTreeMap::new(), BTreeMap::new());
    while let Some(l) = line(bytes, &mut pos) {
        let t: Vec<&str> = l.split(' ').collect();
        match t[0] {
            "SCALARS" => {
                assert_eq!(
                    line(bytes, &mut pos).as_deref(),
                    Some("LOOKUP_TABLE default")
                );
                let v: Vec<f64> = match t[2] {
                    "double" => doubles(array(bytes, &mut pos, n, 8)),
                    "int" => array(bytes, &mut pos, n, 4)
                        .into_iter()
                        .map(|b| f64::from(b as u32 as i32))
                        .collect(),
                    other => panic!("unexpected type {other}"),
                };
                scalars.insert(t[1].to_string(), v);
            }
            "VECTORS" => {
                assert_eq!(t[2], "double", "{l}");
                vectors.insert(
                    t[1].to_string(),
                    triples(doubles(array(bytes, &mut pos, 3 * n, 8))),
                );
            }
            other => panic!("unexpected line '{other}'"),
        }
    }
    VtkGrid {
        dims,
        points,
        scalars,
        vectors,
    }
}
