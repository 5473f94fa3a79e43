//! Bad input to the plane checks is an error that says what is wrong, never a made-up
//! plane and never a panic.

use scantwin_core::cloud_io::{PlyWriter, read_ply};
use scantwin_core::planes::{
    ExtractionConfig, Iterations, MeasureConfig, OutlierConfig, PlaneError, PointSet, RansacConfig,
    extract_planes, measure_room, remove_statistical_outliers, segment_plane, voxel_downsample,
};

fn square(n: usize) -> Vec<[f64; 3]> {
    (0..n * n)
        .map(|i| [(i % n) as f64 * 0.1, (i / n) as f64 * 0.1, 1.0])
        .collect()
}

#[test]
fn an_empty_cloud_is_refused() {
    assert_eq!(PointSet::from_points(&[]), Err(PlaneError::Empty));
    let message = PlaneError::Empty.to_string();
    assert_eq!(message, "the cloud has no points");
}

#[test]
fn non_finite_coordinates_are_counted_and_the_first_is_named() {
    let mut points = square(10);
    points[7] = [0.5, 0.25, f64::NAN];
    points[40][0] = f64::INFINITY;
    points[41][1] = f64::NEG_INFINITY;
    let err = PointSet::from_points(&points).unwrap_err();
    let PlaneError::NonFinite {
        count,
        first_index,
        first_point,
    } = err.clone()
    else {
        panic!("{err:?}");
    };
    assert_eq!((count, first_index), (3, 7));
    assert!(first_point[2].is_nan());
    let message = err.to_string();
    assert!(
        message.starts_with(
            "3 point(s) have non-finite coordinates; the first is point 7 at (0.5, 0.25, NaN)"
        ),
        "{message}"
    );
}

#[test]
fn a_nan_read_from_a_ply_file_is_refused_with_its_index() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.ply");
    let mut writer = PlyWriter::create(&path).unwrap();
    writer.push(0.0, 0.0, 0.0, 0.0, 0).unwrap();
    writer.push(1.0, f32::NAN, 0.0, 0.0, 0).unwrap();
    writer.finish().unwrap();
    let cloud = read_ply(&path).unwrap();
    assert!(matches!(
        PointSet::from_cloud(&cloud),
        Err(PlaneError::NonFinite {
            count: 1,
            first_index: 1,
            ..
        })
    ));
}

#[test]
fn an_unreadable_file_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("missing.ply");
    let err = read_ply(&path).unwrap_err().to_string();
    assert!(err.contains("missing.ply"), "{err}");
    let garbage = dir.path().join("garbage.ply");
    std::fs::write(&garbage, b"not a cloud").unwrap();
    let err = read_ply(&garbage).unwrap_err().to_string();
    assert!(err.contains("garbage.ply"), "{err}");
}

#[test]
fn too_few_points_are_refused_by_each_step() {
    let two = PointSet::from_points(&[[0.0; 3], [1.0, 0.0, 0.0]]).unwrap();
    assert_eq!(
        segment_plane(&two, &RansacConfig::default()),
        Err(PlaneError::TooFewPoints {
            step: "RANSAC",
            found: 2,
            needed: 3
        })
    );
    let hundred = PointSet::from_points(&square(10)).unwrap();
    assert!(matches!(
        extract_planes(&hundred, &ExtractionConfig::default()),
        Err(PlaneError::TooFewPoints {
            found: 100,
            needed: 500,
            ..
        })
    ));
    let config = OutlierConfig {
        neighbours: 100,
        n_sigma: 2.0,
    };
    assert!(matches!(
        remove_statistical_outliers(&hundred, &config),
        Err(PlaneError::TooFewPoints {
            found: 100,
            needed: 101,
            ..
        })
    ));
    // measure_room passes its steps' errors on.
    assert!(matches!(
        measure_room(&hundred, &MeasureConfig::default(), None),
        Err(PlaneError::TooFewPoints { .. })
    ));
}

#[test]
fn a_cloud_without_a_plane_has_no_plane_found() {
    // Points on a helix: no three of them span a plane holding 500.
    let helix: Vec<[f64; 3]> = (0..2000)
        .map(|i| {
            let t = f64::from(i) * 0.05;
            [t.cos(), t.sin(), 0.01 * t]
        })
        .collect();
    let set = PointSet::from_points(&helix).unwrap();
    let config = ExtractionConfig {
        ransac: RansacConfig {
            threshold_m: 0.005,
            iterations: Iterations::Fixed { iterations: 200 },
            ..RansacConfig::default()
        },
        ..ExtractionConfig::default()
    };
    let err = extract_planes(&set, &config).unwrap_err();
    let PlaneError::NoPlane {
        points,
        best_inliers,
        min_inliers,
        iterations,
        ..
    } = err
    else {
        panic!("{err:?}");
    };
    assert_eq!((points, min_inliers, iterations), (2000, 500, 200));
    assert!(best_inliers < 500);
    // Collinear points: every sample is degenerate.
    let line: Vec<[f64; 3]> = (0..600).map(|i| [f64::from(i), 0.0, 0.0]).collect();
    let line = PointSet::from_points(&line).unwrap();
    assert!(matches!(
        segment_plane(&line, &RansacConfig::default()),
        Err(PlaneError::NoPlane {
            best_inliers: 0,
            ..
        })
    ));
}

#[test]
fn settings_out_of_range_are_named() {
    let set = PointSet::from_points(&square(30)).unwrap();
    let bad_threshold = RansacConfig {
        threshold_m: -1.0,
        ..RansacConfig::default()
    };
    let err = segment_plane(&set, &bad_threshold).unwrap_err();
    assert_eq!(
        err.to_string(),
        "setting `threshold_m` = -1: expected a finite number > 0"
    );
    let bad_confidence = RansacConfig {
        iterations: Iterations::Adaptive {
            confidence: 1.0,
            max_iterations: 10,
        },
        ..RansacConfig::default()
    };
    assert!(matches!(
        segment_plane(&set, &bad_confidence),
        Err(PlaneError::InvalidSetting {
            name: "confidence",
            ..
        })
    ));
    assert!(matches!(
        voxel_downsample(&set, 0.0),
        Err(PlaneError::InvalidSetting {
            name: "voxel_m",
            ..
        })
    ));
    assert!(matches!(
        voxel_downsample(&set, 1e-300),
        Err(PlaneError::InvalidSetting {
            name: "voxel_m",
            ..
        })
    ));
    let config = ExtractionConfig {
        min_inliers: 2,
        ..ExtractionConfig::default()
    };
    assert!(matches!(
        extract_planes(&set, &config),
        Err(PlaneError::InvalidSetting {
            name: "min_inliers",
            ..
        })
    ));
}
