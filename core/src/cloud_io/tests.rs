//! PLY writer → reader round trips and every way a file can be wrong.

use std::path::{Path, PathBuf};

use super::*;

fn points(n: u32) -> Vec<StoredPoint> {
    (0..n)
        .map(|i| StoredPoint {
            position_m: [i as f32 * 0.25, -(i as f32) / 3.0, 2.35 + i as f32 * 1e-3],
            time_s: 1_700_000_000.0 + f64::from(i) * 2e-4,
            scan: i / 7,
        })
        .collect()
}

fn write(path: &Path, points: &[StoredPoint]) -> u64 {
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
        let bits = |p: &StoredPoint| p.position_m.map(f32::to_bits);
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
fn an_unfinished_file_never_reads_as_a_complete_cloud() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cloud.ply");
    {
        let mut writer = PlyWriter::create(&path).unwrap();
        writer.push(1.0, 2.0, 3.0, 4.0, 5).unwrap();
        assert_eq!(writer.len(), 1);
    }
    // The header still says 0 points and data follows, so even opened by hand the file
    // does not read as a complete cloud.
    assert!(matches!(
        read_ply(&path),
        Err(CloudIoError::TrailingData { points: 0, .. })
    ));
    // Finishing a new writer replaces it.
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
fn an_unknown_encoding_is_named() {
    let dir = tempfile::tempdir().unwrap();
    for format in ["binary_middle_endian 1.0", "ascii 2.0"] {
        let line = format!("format {format}");
        let mut header = GOOD_HEADER;
        header[1] = &line;
        let err = read_ply(file_with(dir.path(), &header, b"")).unwrap_err();
        assert!(
            matches!(&err, CloudIoError::UnsupportedFormat { format: f, .. } if f == format),
            "{err}"
        );
    }
}

/// The same two points in every encoding, with double coordinates, another property
/// order, extra properties, an element before the vertices and faces after them.
#[test]
fn ascii_big_endian_double_and_any_property_order_read_alike() {
    let dir = tempfile::tempdir().unwrap();
    let want = [[1.5f32, -2.25, 3.125], [0.1, 0.2, 0.3]];
    let header = |format: &str| {
        [
            "ply".to_owned(),
            format!("format {format} 1.0"),
            "comment from another tool".to_owned(),
            "element camera 1".to_owned(),
            "property float view_px".to_owned(),
            "element vertex 2".to_owned(),
            "property uchar red".to_owned(),
            "property double z".to_owned(),
            "property list uchar int extra".to_owned(),
            "property double x".to_owned(),
            "property float y".to_owned(),
            "property float nx".to_owned(),
            "element face 1".to_owned(),
            "property list uchar int vertex_indices".to_owned(),
        ]
    };
    let ascii = "7.5\n200 3.125 2 4 5 1.5 -2.25 0\n17 0.30000001192092896 0 0.10000000149011612 0.2 1\n3 0 1 1\n";
    let mut files = vec![("ascii", ascii.as_bytes().to_vec())];
    for big in [false, true] {
        let mut data = Vec::new();
        let mut put = |bytes: &[u8]| {
            let mut b = bytes.to_vec();
            if big {
                b.reverse();
            }
            data.extend_from_slice(&b);
        };
        put(&7.5f32.to_le_bytes());
        for (i, p) in want.iter().enumerate() {
            put(&[200 + i as u8]);
            put(&f64::from(p[2]).to_le_bytes());
            put(&[2]);
            put(&4i32.to_le_bytes());
            put(&5i32.to_le_bytes());
            put(&f64::from(p[0]).to_le_bytes());
            put(&p[1].to_le_bytes());
            put(&0f32.to_le_bytes());
        }
        put(&[3]);
        for v in [0i32, 1, 1] {
            put(&v.to_le_bytes());
        }
        let name = if big {
            "binary_big_endian"
        } else {
            "binary_little_endian"
        };
        files.push((name, data));
    }
    for (format, data) in files {
        let header = header(format);
        let header: Vec<&str> = header.iter().map(String::as_str).collect();
        let cloud = read_ply(file_with(dir.path(), &header, &data)).unwrap();
        let got: Vec<[f32; 3]> = cloud.points.iter().map(|p| p.position_m).collect();
        assert_eq!(got, want, "{format}");
        assert!(cloud.points.iter().all(|p| p.time_s == 0.0 && p.scan == 0));
    }
}

#[test]
fn what_a_cloud_lacks_is_named_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&[&str], &str); 4] = [
        (
            &[
                "ply",
                "format ascii 1.0",
                "element vertex 1",
                "property float x",
                "property float y",
            ],
            "element vertex has no property `z` (it has: x, y)",
        ),
        (
            &[
                "ply",
                "format ascii 1.0",
                "element face 0",
                "property list uchar int vertex_indices",
            ],
            "no `element vertex`: not a point cloud",
        ),
        (
            &[
                "ply",
                "format binary_little_endian 1.0",
                "element vertex 1",
                "property list uchar float x",
                "property float y",
                "property float z",
            ],
            "property `x` of element vertex is a list: a scalar is needed",
        ),
        (
            &[
                "ply",
                "format ascii 1.0",
                "element vertex 1",
                "property quad x",
            ],
            "PLY header line 4: unknown property type `quad`",
        ),
    ];
    for (header, needle) in cases {
        let path = file_with(dir.path(), header, b"");
        let err = read_ply(&path).unwrap_err().to_string();
        assert_eq!(err, format!("{}: {needle}", path.display()));
    }
    let header = [
        "ply",
        "format ascii 1.0",
        "element vertex 2",
        "property float x",
        "property float y",
        "property float z",
    ];
    let path = file_with(dir.path(), &header, b"1 2 3\n4 five 6\n");
    let err = read_ply(&path).unwrap_err().to_string();
    assert_eq!(
        err,
        format!("{}: vertex 1: y `five` is not a number", path.display())
    );
    let path = file_with(dir.path(), &header, b"1 2 3\n4 5\n");
    assert!(matches!(
        read_ply(&path),
        Err(CloudIoError::Truncated {
            expected: 2,
            found: 1,
            ..
        })
    ));
}

/// numpy-style type names are the same types.
#[test]
fn numpy_type_names_are_the_same_types() {
    let dir = tempfile::tempdir().unwrap();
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
        vec![StoredPoint {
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
            .starts_with("/nonexistent-dir/cloud.ply: cannot create"),
        "{err}"
    );
}
