//! The geometry of a triangulation lidar (the YDLIDAR X4): the laser and the camera sit on
//! a baseline beside the head's centre, so a point measured at head angle `u` and range
//! `d` lies at angle `u + c(d)` from the centre. The device sends `u` and `d`; the host
//! adds `c(d)`. The simulator places its samples by the same function, so the angle a
//! host computes is the direction the simulated beam went.

/// The X4's angle correction for a range `d` in mm, rad:
/// `atan(21.8 · (155.3 − d) / (155.3 · d))`, 0 for `d = 0` (no return). It is +0.04 rad
/// (2.4°) at the shortest range (0.12 m), 0 at 155.3 mm and tends to −0.139 rad (−8°)
/// far away.
///
/// ```
/// use scantwin_core::sensor::triangulation_correction_rad;
/// assert_eq!(triangulation_correction_rad(155.3), 0.0);
/// assert_eq!(triangulation_correction_rad(0.0), 0.0);
/// assert!((triangulation_correction_rad(1e9) + 0.139_46).abs() < 1e-4);
/// ```
pub fn triangulation_correction_rad(range_mm: f64) -> f64 {
    if range_mm == 0.0 {
        return 0.0;
    }
    (21.8 * (155.3 - range_mm) / (155.3 * range_mm)).atan()
}
