//! Mesh files: OBJ (through `tobj`), STL (through `stl_io`, ASCII or binary) and PLY
//! (ASCII or binary, its `vertex` and `face` elements) into triangles, placed in the
//! world.

use std::io::Cursor;

use nalgebra::{Isometry3, Point3, Vector3};

use crate::scene::MeshObstacle;

/// A mesh's triangles, in world coordinates.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct MeshGeometry {
    /// Vertices, m.
    pub vertices_m: Vec<[f64; 3]>,
    /// Triangles as indices into `vertices_m`, wound as the file has them.
    pub triangles: Vec<[u32; 3]>,
}

/// The file formats a mesh can come in, told by the file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum MeshFormat {
    /// Wavefront OBJ (faces are triangulated; materials are ignored).
    Obj,
    /// STL, ASCII or binary.
    Stl,
    /// PLY, ASCII or binary (little or big endian): `vertex` x, y, z and `face`
    /// vertex indices (polygons are split into fans of triangles).
    Ply,
}

impl MeshFormat {
    /// The format of `path` by its extension (case-insensitive), if it is known.
    pub fn of_path(path: &str) -> Option<MeshFormat> {
        let extension = std::path::Path::new(path)
            .extension()?
            .to_str()?
            .to_ascii_lowercase();
        match extension.as_str() {
            "obj" => Some(MeshFormat::Obj),
            "stl" => Some(MeshFormat::Stl),
            "ply" => Some(MeshFormat::Ply),
            _ => None,
        }
    }
}

/// Reads a mesh file (`.obj`, `.stl` or `.ply`) as a solid in the file's own
/// coordinates: the triangles a scene's mesh obstacle of that file has before it is
/// placed. The error names the file.
pub fn read_mesh_file(path: &std::path::Path) -> Result<crate::Solid, String> {
    let name = path.display();
    let format = path
        .to_str()
        .and_then(MeshFormat::of_path)
        .ok_or_else(|| format!("{name}: expected a file ending in .obj, .stl or .ply"))?;
    let bytes = std::fs::read(path).map_err(|e| format!("{name}: cannot read: {e}"))?;
    let mesh = parse_mesh(&bytes, format).map_err(|e| format!("{name}: {e}"))?;
    Ok(crate::Solid {
        name: name.to_string(),
        shape: crate::Shape::TriMesh {
            vertices_m: mesh.vertices_m,
            triangles: mesh.triangles,
        },
        reflectivity: 1.0,
    })
}

/// Parses a mesh file's bytes into triangles in the file's own coordinates.
pub(crate) fn parse_mesh(bytes: &[u8], format: MeshFormat) -> Result<MeshGeometry, String> {
    let mesh = match format {
        MeshFormat::Obj => parse_obj(bytes)?,
        MeshFormat::Stl => parse_stl(bytes)?,
        MeshFormat::Ply => parse_ply(bytes)?,
    };
    if mesh.triangles.is_empty() {
        return Err("the file holds no triangles".to_owned());
    }
    if let Some(v) = mesh
        .vertices_m
        .iter()
        .find(|v| v.iter().any(|c| !c.is_finite()))
    {
        return Err(format!("the file has a vertex that is not finite: {v:?}"));
    }
    Ok(mesh)
}

fn parse_obj(bytes: &[u8]) -> Result<MeshGeometry, String> {
    // tobj's `merging` and `reordering` features add fields: keep the update.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
        ..tobj::LoadOptions::default()
    };
    // Materials (`mtllib`) do not matter to the lidar: the scene gives the material.
    let (models, _materials) = tobj::load_obj_buf(&mut Cursor::new(bytes), &options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| format!("not a valid OBJ file: {e}"))?;
    let mut mesh = MeshGeometry::default();
    for model in &models {
        let offset = u32::try_from(mesh.vertices_m.len())
            .map_err(|_| "the OBJ file has too many vertices".to_owned())?;
        let positions = &model.mesh.positions;
        mesh.vertices_m.extend(
            positions
                .chunks_exact(3)
                .map(|p| [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])]),
        );
        for t in model.mesh.indices.chunks_exact(3) {
            mesh.triangles
                .push([t[0] + offset, t[1] + offset, t[2] + offset]);
        }
    }
    Ok(mesh)
}

fn parse_stl(bytes: &[u8]) -> Result<MeshGeometry, String> {
    let stl = stl_io::read_stl(&mut Cursor::new(bytes))
        .map_err(|e| format!("not a valid STL file: {e}"))?;
    let vertices_m = stl
        .vertices
        .iter()
        .map(|v| [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])])
        .collect();
    let triangles = stl
        .faces
        .iter()
        .map(|f| {
            let index = |i: usize| {
                u32::try_from(f.vertices[i])
                    .map_err(|_| "the STL file has too many vertices".to_owned())
            };
            Ok([index(0)?, index(1)?, index(2)?])
        })
        .collect::<Result<_, String>>()?;
    Ok(MeshGeometry {
        vertices_m,
        triangles,
    })
}

/// A PLY scalar type: its size in bytes.
fn ply_scalar_size(name: &str) -> Option<usize> {
    Some(match name {
        "char" | "uchar" | "int8" | "uint8" => 1,
        "short" | "ushort" | "int16" | "uint16" => 2,
        "int" | "uint" | "float" | "int32" | "uint32" | "float32" => 4,
        "double" | "float64" => 8,
        _ => return None,
    })
}

/// One value of PLY scalar type `name` from `bytes` (its size long).
fn ply_decode(name: &str, bytes: &[u8], big_endian: bool) -> f64 {
    let mut b = bytes.to_vec();
    if big_endian {
        b.reverse();
    }
    let get = |n: usize| {
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(&b[..n]);
        a
    };
    match name {
        "char" | "int8" => f64::from(b[0] as i8),
        "uchar" | "uint8" => f64::from(b[0]),
        "short" | "int16" => f64::from(i16::from_le_bytes([b[0], b[1]])),
        "ushort" | "uint16" => f64::from(u16::from_le_bytes([b[0], b[1]])),
        "int" | "int32" => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        "uint" | "uint32" => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        "float" | "float32" => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        _ => f64::from_le_bytes(get(8)),
    }
}

/// A PLY property: a scalar, or a list with its count and item types.
enum PlyProperty {
    Scalar(String, String),
    List(String, String, String),
}

fn parse_ply(bytes: &[u8]) -> Result<MeshGeometry, String> {
    const END: &[u8] = b"end_header";
    let end = bytes
        .windows(END.len())
        .position(|w| w == END)
        .ok_or("a PLY file without `end_header`")?;
    let body_start = bytes[end..]
        .iter()
        .position(|&b| b == b'\n')
        .map(|i| end + i + 1)
        .ok_or("a PLY header that does not end")?;
    let header = std::str::from_utf8(&bytes[..end]).map_err(|_| "a PLY header that is not text")?;
    let mut lines = header.lines();
    if lines.next().map(str::trim) != Some("ply") {
        return Err("not a PLY file (no `ply` line)".to_owned());
    }
    let mut format = None;
    let mut elements: Vec<(String, usize, Vec<PlyProperty>)> = Vec::new();
    for (n, line) in lines.enumerate() {
        let at = n + 2;
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["format", f, _] => format = Some((*f).to_owned()),
            ["element", name, count] => {
                let count = count
                    .parse()
                    .map_err(|_| format!("PLY header line {at}: `{count}` is not a count"))?;
                elements.push(((*name).to_owned(), count, Vec::new()));
            }
            ["property", "list", count, item, name] => elements
                .last_mut()
                .ok_or(format!(
                    "PLY header line {at}: a property before any element"
                ))?
                .2
                .push(PlyProperty::List(
                    (*name).to_owned(),
                    (*count).to_owned(),
                    (*item).to_owned(),
                )),
            ["property", kind, name] => elements
                .last_mut()
                .ok_or(format!(
                    "PLY header line {at}: a property before any element"
                ))?
                .2
                .push(PlyProperty::Scalar((*name).to_owned(), (*kind).to_owned())),
            ["comment", ..] | ["obj_info", ..] | [] => {}
            _ => return Err(format!("PLY header line {at}: cannot read `{line}`")),
        }
    }
    let big_endian = match format.as_deref() {
        Some("ascii") => None,
        Some("binary_little_endian") => Some(false),
        Some("binary_big_endian") => Some(true),
        other => return Err(format!("PLY format {other:?}: expected ascii or binary")),
    };
    for (_, _, properties) in &elements {
        for p in properties {
            let (PlyProperty::Scalar(_, t) | PlyProperty::List(_, _, t)) = p;
            let count = match p {
                PlyProperty::List(_, c, _) => Some(c.as_str()),
                PlyProperty::Scalar(..) => None,
            };
            for t in std::iter::once(t.as_str()).chain(count) {
                if ply_scalar_size(t).is_none() {
                    return Err(format!("PLY property type `{t}` is not a PLY type"));
                }
            }
        }
    }
    // The values in file order: ASCII words, or binary values by their types.
    let body = &bytes[body_start..];
    let text = match big_endian {
        None => Some(std::str::from_utf8(body).map_err(|_| "a PLY ASCII body that is not text")?),
        Some(_) => None,
    };
    let mut words = text.map(str::split_ascii_whitespace);
    let mut offset = 0;
    let mut next = |kind: &str| -> Result<f64, String> {
        if let Some(words) = &mut words {
            let word = words
                .next()
                .ok_or("the PLY file ends before its elements do")?;
            return word
                .parse()
                .map_err(|_| format!("PLY value `{word}` is not a number"));
        }
        let size = ply_scalar_size(kind).unwrap_or(8);
        let value = body
            .get(offset..offset + size)
            .ok_or("the PLY file ends before its elements do")?;
        offset += size;
        Ok(ply_decode(kind, value, big_endian == Some(true)))
    };
    let mut mesh = MeshGeometry::default();
    let mut has_xyz = false;
    for (name, count, properties) in &elements {
        for _ in 0..*count {
            let mut xyz = [0.0; 3];
            for p in properties {
                match p {
                    PlyProperty::Scalar(prop, kind) => {
                        let v = next(kind)?;
                        if name == "vertex" {
                            match prop.as_str() {
                                "x" => xyz[0] = v,
                                "y" => xyz[1] = v,
                                "z" => xyz[2] = v,
                                _ => {}
                            }
                        }
                    }
                    PlyProperty::List(prop, count_kind, item_kind) => {
                        let n = next(count_kind)?;
                        if !(0.0..=1e6).contains(&n) {
                            return Err(format!("PLY list `{prop}` of {n} items"));
                        }
                        let items =
                            (0..n as usize)
                                .map(|_| next(item_kind))
                                .collect::<Result<Vec<f64>, String>>()?;
                        if name == "face" && (prop == "vertex_indices" || prop == "vertex_index") {
                            let index = |v: f64| -> Result<u32, String> {
                                if v >= 0.0 && v.fract() == 0.0 && v < f64::from(u32::MAX) {
                                    Ok(v as u32)
                                } else {
                                    Err(format!("PLY face index {v} is not a vertex index"))
                                }
                            };
                            for k in 1..items.len().saturating_sub(1) {
                                mesh.triangles.push([
                                    index(items[0])?,
                                    index(items[k])?,
                                    index(items[k + 1])?,
                                ]);
                            }
                        }
                    }
                }
            }
            if name == "vertex" {
                mesh.vertices_m.push(xyz);
            }
        }
        if name == "vertex" {
            has_xyz = ["x", "y", "z"].iter().all(|axis| {
                properties
                    .iter()
                    .any(|p| matches!(p, PlyProperty::Scalar(n, _) if n == axis))
            });
        }
    }
    if !has_xyz {
        return Err("a PLY file without vertex x, y, z".to_owned());
    }
    let vertices = mesh.vertices_m.len();
    if let Some(t) = mesh
        .triangles
        .iter()
        .find(|t| t.iter().any(|&i| i as usize >= vertices))
    {
        return Err(format!(
            "PLY face {t:?} names a vertex past the {vertices} there are"
        ));
    }
    Ok(mesh)
}

impl MeshObstacle {
    /// `world_from_mesh` without the scale: yaw about z, then `position_m`.
    pub fn world_from_mesh(&self) -> Isometry3<f64> {
        Isometry3::new(
            Vector3::from(self.position_m),
            Vector3::z() * self.yaw_deg.to_radians(),
        )
    }
}

impl MeshGeometry {
    /// The mesh scaled by `mesh.scale`, turned and moved into the world.
    pub fn placed(mut self, mesh: &MeshObstacle) -> MeshGeometry {
        let world_from_mesh = mesh.world_from_mesh();
        for v in &mut self.vertices_m {
            let p = world_from_mesh * Point3::from(Vector3::from(*v) * mesh.scale);
            *v = [p.x, p.y, p.z];
        }
        self
    }

    /// The axis-aligned bounds of the vertices (min, max); `None` with no vertices.
    pub fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        let first = *self.vertices_m.first()?;
        Some(
            self.vertices_m
                .iter()
                .fold((first, first), |(mut lo, mut hi), v| {
                    for k in 0..3 {
                        lo[k] = lo[k].min(v[k]);
                        hi[k] = hi[k].max(v[k]);
                    }
                    (lo, hi)
                }),
        )
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    /// A unit cube: eight corners, six quads (twelve triangles once split).
    const CORNERS: [[f64; 3]; 8] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [1.0, 1.0, 1.0],
        [0.0, 1.0, 1.0],
    ];
    const QUADS: [[u32; 4]; 6] = [
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [1, 2, 6, 5],
        [2, 3, 7, 6],
        [3, 0, 4, 7],
    ];

    fn header(format: &str, extra: &str) -> String {
        format!(
            "ply\nformat {format} 1.0\ncomment a cube\nelement vertex 8\nproperty double x\n\
             property float y\nproperty float z\n{extra}element face 6\n\
             property list uchar int vertex_indices\nend_header\n"
        )
    }

    fn check(mesh: &MeshGeometry) {
        assert_eq!(mesh.vertices_m, CORNERS.to_vec());
        assert_eq!(mesh.triangles.len(), 12);
        assert_eq!(mesh.triangles[0], [0, 3, 2]);
        assert_eq!(mesh.triangles[1], [0, 2, 1]);
    }

    #[test]
    fn ply_meshes_read_in_ascii_and_both_binary_orders() {
        let mut ascii = header("ascii", "property uchar red\n");
        for v in CORNERS {
            ascii += &format!("{} {} {} 200\n", v[0], v[1], v[2]);
        }
        for q in QUADS {
            ascii += &format!("4 {} {} {} {}\n", q[0], q[1], q[2], q[3]);
        }
        check(&parse_mesh(ascii.as_bytes(), MeshFormat::Ply).unwrap());

        for (format, big) in [("binary_little_endian", false), ("binary_big_endian", true)] {
            let mut bytes = header(format, "").into_bytes();
            let order = |b: &[u8]| -> Vec<u8> {
                let mut b = b.to_vec();
                if big {
                    b.reverse();
                }
                b
            };
            for v in CORNERS {
                bytes.extend(order(&v[0].to_le_bytes()));
                bytes.extend(order(&(v[1] as f32).to_le_bytes()));
                bytes.extend(order(&(v[2] as f32).to_le_bytes()));
            }
            for q in QUADS {
                bytes.push(4);
                for i in q {
                    bytes.extend(order(&(i as i32).to_le_bytes()));
                }
            }
            check(&parse_mesh(&bytes, MeshFormat::Ply).unwrap());
            // Cut short: refused, not misread.
            let err = parse_mesh(&bytes[..bytes.len() - 3], MeshFormat::Ply).unwrap_err();
            assert!(err.contains("ends before"), "{err}");
        }
    }

    #[test]
    fn bad_ply_meshes_are_refused_naming_what_is_wrong() {
        let no_xyz = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float u\n\
                      element face 1\nproperty list uchar int vertex_indices\nend_header\n0\n3 0 0 0\n";
        let err = parse_mesh(no_xyz.as_bytes(), MeshFormat::Ply).unwrap_err();
        assert!(err.contains("without vertex x, y, z"), "{err}");
        let past = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
                    property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
                    end_header\n0 0 0\n3 0 1 2\n";
        let err = parse_mesh(past.as_bytes(), MeshFormat::Ply).unwrap_err();
        assert!(err.contains("past the 1"), "{err}");
        let err = parse_mesh(
            b"ply\nformat ascii 1.0\nelement vertex 0\n",
            MeshFormat::Ply,
        )
        .unwrap_err();
        assert!(err.contains("end_header"), "{err}");
        let odd = "ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n0\n";
        let err = parse_mesh(odd.as_bytes(), MeshFormat::Ply).unwrap_err();
        assert!(err.contains("`quad` is not a PLY type"), "{err}");
    }
}
