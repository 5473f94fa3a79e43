//! Mesh files: OBJ (through `tobj`) and STL (through `stl_io`, ASCII or binary) into
//! triangles, placed in the world.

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
            _ => None,
        }
    }
}

/// Reads a mesh file (`.obj`, or `.stl` ASCII or binary) as a solid in the file's own
/// coordinates: the triangles a scene's mesh obstacle of that file has before it is
/// placed. The error names the file.
pub fn read_mesh_file(path: &std::path::Path) -> Result<crate::Solid, String> {
    let name = path.display();
    let format = path
        .to_str()
        .and_then(MeshFormat::of_path)
        .ok_or_else(|| format!("{name}: expected a file ending in .obj or .stl"))?;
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
