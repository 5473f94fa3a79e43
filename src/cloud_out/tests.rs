//! LAS / LAZ writer → `las` crate reader round trips, and the format chosen by extension.

// Tests panic on purpose.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use super::las_writer::LAS_SCALE_M;
use super::*;

/// (position m, time s, scan) of a few points around an absolute recording time.
fn points() -> Vec<([f64; 3], f64, u32)> {
    (0..500u32)
        .map(|i| {
            let f = f64::from(i);
            let position_m = [
                12.345_678_9 + f * 0.013_7,
                -3.210_987 + (f * 0.37).sin() * 2.5,
                2.35 - f * 1.23e-5,
            ];
            (position_m, 1_700_000_123.456_789 + f * 2e-4, 65_530 + i / 3)
        })
        .collect()
}

fn write(path: &Path, compressed: bool, points: &[([f64; 3], f64, u32)]) -> u64 {
    let mut writer = LasWriter::create(path, compressed).unwrap();
    for &(position_m, time_s, scan) in points {
        writer.push(position_m, time_s, scan).unwrap();
    }
    writer.finish().unwrap()
}

fn round_trip(name: &str, compressed: bool) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    let original = points();
    assert_eq!(write(&path, compressed, &original), original.len() as u64);

    let mut reader = las::Reader::from_path(&path).unwrap();
    let header = reader.header().clone();
    assert_eq!(header.point_format().to_u8().unwrap(), 1);
    assert_eq!(header.point_format().is_compressed, compressed);
    assert_eq!(header.version(), las::Version::new(1, 2));
    assert_eq!(header.number_of_points(), original.len() as u64);
    assert_eq!(
        header.number_of_points_by_return(1),
        Some(original.len() as u64)
    );
    assert_eq!(
        header.date(),
        None,
        "no wall-clock date: byte-identical output"
    );
    let transforms = header.transforms();
    for (axis, t) in [transforms.x, transforms.y, transforms.z]
        .iter()
        .enumerate()
    {
        assert_eq!(t.scale, LAS_SCALE_M, "axis {axis}");
        assert_eq!(
            t.offset,
            original[0].0[axis].round(),
            "axis {axis}: first point, whole metres"
        );
    }

    let data = reader.read_all().unwrap();
    let read: Vec<las::Point> = data.points().map(Result::unwrap).collect();
    assert_eq!(read.len(), original.len());
    let mut min = [f64::INFINITY; 3];
    let mut max = [f64::NEG_INFINITY; 3];
    for (i, (point, &(position_m, time_s, scan))) in read.iter().zip(&original).enumerate() {
        let got = [point.x, point.y, point.z];
        for axis in 0..3 {
            let error = (got[axis] - position_m[axis]).abs();
            assert!(
                error <= LAS_SCALE_M / 2.0 + 1e-9,
                "point {i} axis {axis}: {} vs {} ({error} m)",
                got[axis],
                position_m[axis]
            );
            min[axis] = min[axis].min(got[axis]);
            max[axis] = max[axis].max(got[axis]);
        }
        let gps_time = point.gps_time.unwrap();
        assert!(
            (gps_time - time_s).abs() < 1e-6,
            "point {i}: {gps_time} vs {time_s}"
        );
        assert_eq!(gps_time, time_s, "point {i}: the f64 is stored as is");
        assert_eq!(point.point_source_id, (scan % 65_536) as u16, "point {i}");
        assert_eq!((point.return_number, point.number_of_returns), (1, 1));
    }
    let bounds = header.bounds();
    for (axis, (lo, hi)) in [
        (bounds.min.x, bounds.max.x),
        (bounds.min.y, bounds.max.y),
        (bounds.min.z, bounds.max.z),
    ]
    .into_iter()
    .enumerate()
    {
        // The las crate rounds the header's bounds outwards to the scale: they hold every
        // point and lie within one step of the extremes.
        let step = LAS_SCALE_M + 1e-9;
        assert!(
            lo <= min[axis] + 1e-9 && min[axis] - lo <= step,
            "axis {axis} min: {lo} vs {}",
            min[axis]
        );
        assert!(
            hi >= max[axis] - 1e-9 && hi - max[axis] <= step,
            "axis {axis} max: {hi} vs {}",
            max[axis]
        );
    }

    // read_cloud, which the viewer uses, agrees.
    let cloud = read_cloud(&path).unwrap();
    assert_eq!(cloud.len(), original.len());
    assert_eq!(cloud[7].time_s, original[7].1);
}

#[test]
fn las_round_trip_within_half_the_scale_with_exact_times_counts_and_bounds() {
    round_trip("cloud.las", false);
}

#[test]
fn laz_round_trip_within_half_the_scale_with_exact_times_counts_and_bounds() {
    round_trip("cloud.laz", true);
}

#[test]
fn the_same_points_give_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.las"), dir.path().join("b.las"));
    write(&a, false, &points());
    write(&b, false, &points());
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn non_finite_and_far_points_are_errors_and_a_dropped_writer_writes_no_header() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.las");
    let mut writer = LasWriter::create(&path, false).unwrap();
    writer.push([1.0, 2.0, 3.0], 10.0, 0).unwrap();
    let err = writer.push([f64::NAN, 2.0, 3.0], 10.1, 0).unwrap_err();
    assert!(err.to_string().contains("bad.las"), "{err}");
    assert!(err.to_string().contains("not finite"), "{err}");
    let err = writer.push([1.0, 3.0e5, 3.0], 10.2, 0).unwrap_err();
    assert!(err.to_string().contains("214 km"), "{err}");
    drop(writer);
    // The `las` writer's drop would have rewritten the header with the counts: an
    // abandoned writer writes nothing more, so the file never reads as holding points.
    let points = las::Reader::from_path(&path).map(|r| r.header().number_of_points());
    assert!(!matches!(points, Ok(n) if n > 0), "{points:?}");
}

#[test]
fn the_extension_selects_the_format_in_any_case() {
    for (name, format) in [
        ("a.ply", CloudFormat::Ply),
        ("a.PLY", CloudFormat::Ply),
        ("a.las", CloudFormat::Las),
        ("dir.x/a.LaS", CloudFormat::Las),
        ("a.laz", CloudFormat::Laz),
        ("a.LAZ", CloudFormat::Laz),
    ] {
        assert_eq!(
            CloudFormat::from_path(Path::new(name)),
            Ok(format),
            "{name}"
        );
    }
    for name in ["a.xyz", "a", "a.ply.partial"] {
        let err = CloudFormat::from_path(Path::new(name)).unwrap_err();
        assert!(err.contains(".ply, .las or .laz"), "{name}: {err}");
    }
}

#[test]
fn cloud_writer_streams_ply_and_las_alike() {
    let dir = tempfile::tempdir().unwrap();
    for (name, format) in [
        ("c.ply", CloudFormat::Ply),
        ("c.las", CloudFormat::Las),
        ("c.laz", CloudFormat::Laz),
    ] {
        let path = dir.path().join(name);
        let mut writer = CloudWriter::create(format, &path).unwrap();
        assert!(writer.is_empty());
        for &(position_m, time_s, scan) in &points() {
            writer.push(position_m, time_s, scan).unwrap();
        }
        assert_eq!(writer.finish().unwrap(), 500, "{name}");
        let cloud = read_cloud(&path).unwrap();
        assert_eq!(cloud.len(), 500, "{name}");
        let want = points()[42].0;
        for axis in 0..3 {
            let got = f64::from(cloud[42].position_m[axis]);
            assert!((got - want[axis]).abs() < 1e-4, "{name} axis {axis}");
        }
    }
}
