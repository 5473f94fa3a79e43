//! scantwin's PLY point layout and the header text.

/// The format written.
pub const PLY_FORMAT: &str = "binary_little_endian 1.0";

/// The vertex properties, in order (PLY type, name).
pub const VERTEX_PROPERTIES: [(&str, &str); 5] = [
    ("float", "x"),
    ("float", "y"),
    ("float", "z"),
    ("double", "time"),
    ("uint", "scan"),
];

/// Bytes of one point: 3 × f32, f64, u32, packed.
pub const POINT_SIZE: usize = 24;

/// Width of the zero-padded vertex count: the writer patches it in place on finish.
pub const COUNT_DIGITS: usize = 10;

/// The most points a file can hold (the count field's width).
pub const MAX_POINTS: u64 = 9_999_999_999;

/// The header before the count, and after it.
pub fn header_parts() -> (String, String) {
    let head = format!(
        "ply\nformat {PLY_FORMAT}\n\
         comment written by scantwin-core {}\n\
         comment time: beam time in s on the recording's clock (stamp_ns * 1e-9)\n\
         comment scan: index of the lidar revolution the point was measured in\n\
         element vertex ",
        env!("CARGO_PKG_VERSION")
    );
    let mut tail = String::from("\n");
    for (ty, name) in VERTEX_PROPERTIES {
        tail.push_str(&format!("property {ty} {name}\n"));
    }
    tail.push_str("end_header\n");
    (head, tail)
}

/// The count field: zero-padded to [`COUNT_DIGITS`] (plain decimal to every reader).
pub fn count_field(points: u64) -> String {
    format!("{points:0width$}", width = COUNT_DIGITS)
}
