//! A revolution as `sensor_msgs/msg/PointCloud2` on `/scan/points`: every sample kept as
//! measured, the way per-point-time lidars (Ouster, Livox) publish their clouds.
//!
//! One point per sample, in the order measured, in the `laser` frame of `/scan`: six
//! `float32` fields at offsets 0, 4, …, 20 (`point_step` 24, little-endian, `height` 1):
//!
//! | field | what |
//! | --- | --- |
//! | `x`, `y`, `z` | the sample in the `laser` frame: `(ρ cos θ, ρ sin θ, 0)`, NaN without a return |
//! | `range` | ρ, m; NaN without a return (or outside the scan's range limits) |
//! | `angle` | θ, the sample's corrected scan angle, rad (the angle `/scan` would give it) |
//! | `t` | the sample's time after the header stamp, s |
//!
//! `is_dense` is false when a sample has no return. Decoding finds the fields by name at
//! the offsets the message gives, so a cloud with more fields, or another order, reads;
//! a missing or mistyped field is an error naming it. The range limits are not in the
//! message: a decoded scan has limits `[0, +∞)` and its no-return samples are NaN, so
//! every sample is valid or not exactly as it was when written.

use super::cdr::{CdrError, CdrReader, CdrWriter};
use crate::sensor::LidarScan;

/// The fields of a point, in the order written.
pub const POINT_FIELDS: [&str; 6] = ["x", "y", "z", "range", "angle", "t"];

/// `sensor_msgs/PointField`'s `FLOAT32`.
const FLOAT32: u8 = 7;

/// Bytes per point as written.
const POINT_STEP: usize = 4 * POINT_FIELDS.len();

/// Writes the body of a `PointCloud2` after its header: the scan's samples.
pub(crate) fn write_scan_points(w: &mut CdrWriter, scan: &LidarScan) {
    let n = scan.len();
    w.write_u32(1);
    w.write_u32(n as u32);
    w.write_len(POINT_FIELDS.len());
    for (k, name) in POINT_FIELDS.iter().enumerate() {
        w.write_string(name);
        w.write_u32((4 * k) as u32);
        w.write_u8(FLOAT32);
        w.write_u32(1);
    }
    w.write_u8(0);
    w.write_u32(POINT_STEP as u32);
    w.write_u32((POINT_STEP * n) as u32);
    let mut data = Vec::with_capacity(POINT_STEP * n);
    let mut dense = true;
    for i in 0..n {
        let angle = scan.beam_angle_rad(i);
        let t = (scan.beam_stamp_ns(i) - scan.stamp_ns) as f64 * 1e-9;
        let range = if scan.is_valid(i) {
            f64::from(scan.ranges_m[i])
        } else {
            dense = false;
            f64::NAN
        };
        let (sin, cos) = angle.sin_cos();
        let angle = scan.angles_rad.get(i).copied().unwrap_or(angle as f32);
        let t = scan.time_offsets_s.get(i).copied().unwrap_or(t as f32);
        for value in [
            (range * cos) as f32,
            (range * sin) as f32,
            if range.is_nan() { f32::NAN } else { 0.0 },
            range as f32,
            angle,
            t,
        ] {
            data.extend_from_slice(&value.to_le_bytes());
        }
    }
    w.write_u8_seq(&data);
    w.write_u8(u8::from(dense));
}

/// Reads the body of a `PointCloud2` after its header into a scan of samples at their
/// own angles and times.
pub(crate) fn read_scan_points(
    r: &mut CdrReader<'_>,
    stamp_ns: i64,
) -> Result<LidarScan, CdrError> {
    let content = |reason: String| CdrError::Content { reason };
    let height = r.read_u32()? as usize;
    let width = r.read_u32()? as usize;
    let mut offsets: [Option<usize>; 3] = [None; 3];
    let wanted = ["range", "angle", "t"];
    for _ in 0..r.read_len(13)? {
        let name = r.read_string()?;
        let offset = r.read_u32()? as usize;
        let datatype = r.read_u8()?;
        let count = r.read_u32()?;
        let Some(k) = wanted.iter().position(|&w| w == name) else {
            continue;
        };
        if datatype != FLOAT32 || count != 1 {
            return Err(content(format!(
                "PointCloud2 field `{name}` is datatype {datatype} × {count}; \
                 it must be one FLOAT32 (datatype 7)"
            )));
        }
        offsets[k] = offsets[k].or(Some(offset));
    }
    let [Some(range_at), Some(angle_at), Some(t_at)] = offsets else {
        let missing = wanted
            .iter()
            .zip(offsets)
            .find(|(_, o)| o.is_none())
            .map_or("", |(name, _)| name);
        return Err(content(format!("PointCloud2 field `{missing}` missing")));
    };
    if r.read_u8()? != 0 {
        return Err(content(
            "PointCloud2 is big-endian; only little-endian is read".into(),
        ));
    }
    let point_step = r.read_u32()? as usize;
    let _row_step = r.read_u32()?;
    let data = r.read_u8_seq()?;
    let _is_dense = r.read_u8()?;
    let points = height.saturating_mul(width);
    let last_field = range_at.max(angle_at).max(t_at);
    if point_step < last_field + 4 || data.len() != points.saturating_mul(point_step) {
        return Err(content(format!(
            "PointCloud2 holds {} data bytes for {points} points of {point_step} bytes \
             with a field at byte {last_field}",
            data.len()
        )));
    }
    let field = |point: &[u8], at: usize| {
        f32::from_le_bytes([point[at], point[at + 1], point[at + 2], point[at + 3]])
    };
    let samples = data
        .chunks_exact(point_step.max(1))
        .map(|p| (field(p, angle_at), field(p, range_at), field(p, t_at)));
    let mut scan = LidarScan::from_samples(stamp_ns, samples, 0.0, 0.0, (0.0, f32::INFINITY));
    if let Some(&last) = scan.time_offsets_s.last() {
        let n = scan.len();
        let period = f64::from(last) / n.saturating_sub(1).max(1) as f64;
        scan.time_increment_s = period as f32;
        scan.scan_time_s = (period * n as f64) as f32;
    }
    Ok(scan)
}
