//! PLY writer → reader round trips and every way a file can be wrong.

use std::path::{Path, PathBuf};

use super::*;

fn points(n: u32) -> Vec<CloudPoint> {
    (0..n)
        .map(|i| CloudPoint {
            position_m: [i as f32 * 0.25, -(i as f32) / 3.0, 2.35 + i as f32 * 1e-3],
            time_s: 1_700_000_000.0 + f64::from(i) * 2e-4,
            scan: i / 7,
        })
        .collect()
}

fn write(path: &Path, points: &[CloudPoint]) -> u64 {
    let mut writer = PlyWriter::create(path).unwrap();
    for p in points {
        let [x, y, z] = p.position_m;
        writer.push(x, y, z, p.time_s, p.scan).unwrap();
    }
    writer.finish().unwrap()
}

fn header_of(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap();
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .unwrap()
        + 11;
    String::from_utf8(bytes[..end].to_vec()).unwrap()
}

/// A file with `header` (lines joined by `\n`, `end_header` appended) and `data`.
fn file_with(dir: &Path, header: &[&str], data: &[u8]) -> PathBuf {
    let path = dir.join("custom.ply");
    let mut bytes = header.join("\n").into_bytes();
    bytes.extend_from_slice(b"\nend_header\n");
    bytes.extend_from_slice(data);
    std::fs::write(&path, bytes).unwrap();
    path
}

const GOOD_HEADER: [&str; 8] = [
    "ply",
    "format binary_little_endian 1.0",
    "element vertex 1",
    "property float x",
    "property float y",
    "property float z",
    "property double time",
    "property uint scan",
];

#[test]
fn points_round_trip_exactly_and_the_header_is_standard() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cloud.ply");
    let mut original = points(1000);
    original[3].position_m[1] = f32::NAN;
    assert_eq!(write(&path, &original), 1000);
    assert!(!partial_path(&path).exists());

    let header = header_of(&path);
    assert!(header.starts_with("ply\nformat binary_little_endian 1.0\n"));
    assert!(header.contains("\nelement vertex 0000001000\n"));
    assert!(header.ends_with(
        "property float x\nproperty float y\nproperty float z\n\
         property double time\nproperty uint scan\nend_header\n"
    ));
    let file_len = std::fs::metadata(&path).unwrap().len();
    assert_eq!(file_len, header.len() as u64 + 1000 * POINT_SIZE as u64);

    let cloud = read_ply(&path).unwrap();
    assert_eq!(cloud.points.len(), 1000);
    for (got, want) in cloud.points.iter().zip(&original) {
        let bits = |p: &CloudPoint| p.position_m.map(f32::to_bits);
        assert_eq!(bits(got), bits(want));
        assert_eq!(got.time_s.to_bits(), want.time_s.to_bits());
        assert_eq!(got.scan, want.scan);
    }
}

#[test]
fn an_empty_cloud_is_a_valid_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("empty.ply");
    assert_eq!(write(&path, &[]), 0);
    assert_eq!(read_ply(&path).unwrap(), Cloud::default());
}

#[test]
fn an_unfinished_writer_leaves_only_a_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cloud.ply");
    std::fs::write(&path, b"an older file").unwrap();
    {
        let mut writer = PlyWriter::create(&path).unwrap();
        writer.push(1.0, 2.0, 3.0, 4.0, 5).unwrap();
        assert_eq!(writer.len(), 1);
    }
    // The final path is untouched; the partial file says 0 points and carries data, so
    // even opened by hand it does not read as a complete cloud.
    assert_eq!(std::fs::read(&path).unwrap(), b"an older file");
    let partial = partial_path(&path);
    assert_eq!(partial.file_name().unwrap(), "cloud.ply.partial");
    assert!(matches!(
        read_ply(&partial),
        Err(CloudIoError::TrailingData { points: 0, .. })
    ));
    // Finishing a new writer replaces the old file.
    write(&path, &points(3));
    assert_eq!(read_ply(&path).unwrap().points, points(3));
}

#[test]
fn truncated_data_yields_the_complete_points_then_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cloud.ply");
    write(&path, &points(10));
    let bytes = std::fs::read(&path).unwrap();
    let cut_path = dir.path().join("cut.ply");
    std::fs::write(&cut_path, &bytes[..bytes.len() - 30]).unwrap();

    let items: Vec<_> = PlyReader::open(&cut_path).unwrap().collect();
    assert_eq!(items.len(), 9);
    assert!(items[..8].iter().all(Result::is_ok));
    let err = items[8].as_ref().unwrap_err();
    assert!(matches!(
        err,
        CloudIoError::Truncated {
            expected: 10,
            found: 8,
            ..
        }
    ));
    assert_eq!(
        err.to_string(),
        format!(
            "{}: truncated: header declares 10 points, data holds 8",
            cut_path.display()
        )
    );
    assert!(matches!(
        read_ply(&cut_path),
        Err(CloudIoError::Truncated { .. })
    ));

    // Cut inside the header.
    std::fs::write(&cut_path, &bytes[..40]).unwrap();
    let err = read_ply(&cut_path).unwrap_err();
    assert!(matches!(err, CloudIoError::BadHeader { .. }), "{err}");
}

#[test]
fn a_file_that_is_not_ply_is_rejected_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cloud.ply");
    std::fs::write(&path, b"\x89MCAP0\r\n and then binary").unwrap();
    let err = read_ply(&path).unwrap_err();
    assert!(matches!(err, CloudIoError::NotPly { .. }));
    assert_eq!(
        err.to_string(),
        format!("{}: not a PLY file (no `ply` magic line)", path.display())
    );
    std::fs::write(&path, b"").unwrap();
    assert!(matches!(read_ply(&path), Err(CloudIoError::NotPly { .. })));
    // A long binary file without newlines stops at the header limit.
    std::fs::write(&path, [b"ply\n".as_slice(), &[b'x'; 100_000]].concat()).unwrap();
    assert!(matches!(
        read_ply(&path),
        Err(CloudIoError::BadHeader { line: 2, .. })
    ));
}

#[test]
fn ascii_and_big_endian_ply_are_unsupported() {
    let dir = tempfile::tempdir().unwrap();
    for format in ["ascii 1.0", "binary_big_endian 1.0"] {
        let line = format!("format {format}");
        let mut header = GOOD_HEADER;
        header[1] = &line;
        let path = file_with(dir.path(), &header, b"");
        let err = read_ply(&path).unwrap_err();
        assert!(
            matches!(&err, CloudIoError::UnsupportedFormat { format: f, .. } if f == format),
            "{err}"
        );
        assert!(err.to_string().contains("binary_little_endian 1.0"));
    }
}

#[test]
fn other_layouts_are_named_in_the_error() {
    let dir = tempfile::tempdir().unwrap();
    // Open3D's default: no time, no scan.
    let path = file_with(dir.path(), &GOOD_HEADER[..6], &[0; 12]);
    let err = read_ply(&path).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "{}: PLY layout `vertex 1: float x, float y, float z` is not scantwin's \
             `vertex: float x, float y, float z, double time, uint scan`",
            path.display()
        )
    );
    // time as float instead of double.
    let mut header = GOOD_HEADER;
    header[6] = "property float time";
    assert!(matches!(
        read_ply(file_with(dir.path(), &header, &[0; 20])),
        Err(CloudIoError::WrongLayout { .. })
    ));
    // A face element too.
    let header = [
        &GOOD_HEADER[..],
        &["element face 0", "property list uchar int vertex_indices"],
    ]
    .concat();
    assert!(matches!(
        read_ply(file_with(dir.path(), &header, &[0; 24])),
        Err(CloudIoError::WrongLayout { .. })
    ));
    // numpy-style type names are the same types.
    let header = [
        "ply",
        "format binary_little_endian 1.0",
        "comment from elsewhere",
        "element vertex 1",
        "property float32 x",
        "property float32 y",
        "property float32 z",
        "property float64 time",
        "property uint32 scan",
    ];
    let mut record = Vec::new();
    for v in [1.0f32, 2.0, 3.0] {
        record.extend_from_slice(&v.to_le_bytes());
    }
    record.extend_from_slice(&0.5f64.to_le_bytes());
    record.extend_from_slice(&9u32.to_le_bytes());
    let cloud = read_ply(file_with(dir.path(), &header, &record)).unwrap();
    assert_eq!(
        cloud.points,
        vec![CloudPoint {
            position_m: [1.0, 2.0, 3.0],
            time_s: 0.5,
            scan: 9
        }]
    );
}

#[test]
fn malformed_headers_name_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let mut header = GOOD_HEADER;
    header[2] = "element vertex many";
    let err = read_ply(file_with(dir.path(), &header, b"")).unwrap_err();
    assert!(
        matches!(err, CloudIoError::BadHeader { line: 3, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("`many` is not a number"));

    let header = ["ply", "element vertex 0", "property float x"];
    let err = read_ply(file_with(dir.path(), &header, b"")).unwrap_err();
    assert!(err.to_string().contains("no format line"), "{err}");
}

#[test]
fn create_in_a_missing_directory_names_the_file() {
    let err = PlyWriter::create("/nonexistent-dir/cloud.ply").unwrap_err();
    assert!(
        err.to_string()
            .starts_with("/nonexistent-dir/cloud.ply.partial: cannot create"),
        "{err}"
    );
}
