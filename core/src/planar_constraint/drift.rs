//! The trajectory's own error, solved with the mount.
//!
//! On a circle the estimated trajectory is not exact: the heading drifts by a few mrad
//! (the IMU's yaw wanders, the filter learns the gyro bias as it goes) and distances
//! carry the odometry's scale error, large at first while the filter learns the wheels'
//! slip. Both move the two views of a surface apart much as a mount error does, so with
//! the trajectory held fixed they bias the angles by as much as the error being
//! calibrated. The correction here is low-order and physical, both parts piecewise
//! linear in time with knots every `spacing` (`φⱼ` the hat function of knot `j`):
//!
//! - the heading `θ'(t) = θ̂(t) + δ(t)`, `δ = Σⱼ δⱼ φⱼ` with `δ₀ = 0` (a constant turn of
//!   everything is the gauge the planes absorb);
//! - the distance scale `s(t) = Σⱼ sⱼ φⱼ`;
//! - the positions re-integrated with both:
//!   `p'(t) = p₀ + ∫ (1 + s) R(δ) dp̂ ≈ p₀ + P(t) + Σⱼ sⱼ Hⱼ(t) + Σⱼ δⱼ Gⱼ(t)`, with
//!   `P = p̂ − p₀`, `Hⱼ(t) = ∫ φⱼ dp̂` and `Gⱼ = J Hⱼ` (`J` the quarter turn): first order
//!   in `s` and `δ` (percent and mrad: the neglected `s δ` and `δ²/2` are a few 1e-4 of
//!   the distance, which the next knot's scale takes up).
//!
//! What separates a mount yaw from a heading error is this coupling: a heading error
//! also bends the path that follows, a mount yaw does not.
//!
//! The parameters interleave by knot, `q = (s₀, s₁, δ₁, s₂, δ₂, …)`, so a beam in the
//! interval of knots `k, k + 1` depends on a leading run of them only.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector2, Vector3};

use crate::calibrate::PosedBeam;

/// `Gⱼ`, `P` and the knot interval of one beam.
#[derive(Debug, Clone, Copy)]
struct BeamBasis {
    /// `P(t)`.
    relative: Vector2<f64>,
    /// The knot interval `[t_k, t_{k+1})` holding the beam's time.
    knot: usize,
    /// The beam's fraction of the way through that interval.
    fraction: f64,
    /// `H_k(t)` and `H_{k+1}(t)`: the knots whose support the beam's time is inside.
    partial: [Vector2<f64>; 2],
}

/// The correction's basis over a set of beams (their base poses sample the trajectory).
#[derive(Debug, Clone)]
pub(crate) struct TrajectoryBasis {
    /// Knots, the fixed first one included.
    knots: usize,
    /// `p₀`: the first beam's base position.
    origin: Vector2<f64>,
    /// `Hⱼ` over knot `j`'s whole support.
    full: Vec<Vector2<f64>>,
    /// One per beam, in the beams' order.
    beams: Vec<BeamBasis>,
    /// Knot spacing, s.
    pub(crate) spacing_s: f64,
    /// A constant heading rate `c` (the gyro bias left in a gyro-integrated heading)
    /// is the last parameter: the heading walk's steps are taken about `c · spacing`.
    heading_rate: bool,
}

/// One random-walk step of the prior: the parameter's index and its predecessor's
/// (`None`: the walk starts there, against zero).
pub(crate) type Step = (usize, Option<usize>);

/// `a` wrapped into (−π, π].
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w - std::f64::consts::TAU
    } else {
        w
    }
}

/// The quarter turn `J v`.
fn quarter(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

impl TrajectoryBasis {
    /// The basis over `beams` with knots every `spacing_s`; `None` when the beams span
    /// less than two knot intervals (nothing to correct).
    pub(crate) fn new(beams: &[PosedBeam], spacing_s: f64) -> Option<Self> {
        Self::with_path(beams, spacing_s, true)
    }

    /// As [`Self::new`]; with `reintegrate` false the uncorrected path is the beams' own
    /// positions (`q = 0` changes nothing), not the path re-integrated along the heading.
    /// The correction terms are the same.
    pub(crate) fn with_path(
        beams: &[PosedBeam],
        spacing_s: f64,
        reintegrate: bool,
    ) -> Option<Self> {
        let mut order: Vec<usize> = (0..beams.len()).collect();
        order.sort_by_key(|&i| beams[i].stamp_ns);
        let (&first, &last) = (order.first()?, order.last()?);
        let t0 = beams[first].stamp_ns;
        let span_s = (beams[last].stamp_ns - t0) as f64 * 1e-9;
        if spacing_s.is_nan() || spacing_s <= 0.0 || span_s < 2.0 * spacing_s {
            return None;
        }
        let knots = (span_s / spacing_s).floor() as usize + 2;
        let position = |i: usize| {
            let t = beams[i].world_from_base.translation.vector;
            Vector2::new(t.x, t.y)
        };
        let locate = |stamp_ns: i64| {
            let u = (stamp_ns - t0) as f64 * 1e-9 / spacing_s;
            let k = (u.floor() as usize).min(knots - 2);
            (k, (u - k as f64).clamp(0.0, 1.0))
        };
        let heading = |i: usize| beams[i].world_from_base.rotation.euler_angles().2;
        let origin = position(first);
        let mut path = Vector2::zeros();
        let mut accumulated = vec![Vector2::zeros(); knots];
        let mut basis = vec![
            BeamBasis {
                relative: Vector2::zeros(),
                knot: 0,
                fraction: 0.0,
                partial: [Vector2::zeros(); 2],
            };
            beams.len()
        ];
        let mut previous = first;
        for &i in &order {
            // Along the heading: the base cannot move sideways.
            let turn = wrap(heading(i) - heading(previous));
            let along = Vector2::new(
                (heading(previous) + turn / 2.0).cos(),
                (heading(previous) + turn / 2.0).sin(),
            );
            let step = along * along.dot(&(position(i) - position(previous)));
            path += step;
            let (k, f) = locate((beams[i].stamp_ns + beams[previous].stamp_ns) / 2);
            accumulated[k] += (1.0 - f) * step;
            accumulated[k + 1] += f * step;
            let (knot, fraction) = locate(beams[i].stamp_ns);
            basis[i] = BeamBasis {
                relative: if reintegrate {
                    path
                } else {
                    position(i) - origin
                },
                knot,
                fraction,
                partial: [accumulated[knot], accumulated[knot + 1]],
            };
            previous = i;
        }
        Some(Self {
            knots,
            origin,
            full: accumulated,
            beams: basis,
            spacing_s,
            heading_rate: false,
        })
    }

    /// The same basis with a constant heading rate as its last parameter.
    pub(crate) fn with_heading_rate(self) -> Self {
        Self {
            heading_rate: true,
            ..self
        }
    }

    /// Index of the heading rate in `q`, when it is a parameter.
    pub(crate) fn heading_rate_index(&self) -> Option<usize> {
        self.heading_rate.then(|| 2 * self.knots - 1)
    }

    /// Parameters of the correction: `s₀`, then `sⱼ, δⱼ` for each later knot.
    pub(crate) fn parameters(&self) -> usize {
        2 * self.knots - 1 + usize::from(self.heading_rate)
    }

    /// Index of `sⱼ` in `q`.
    fn scale_index(j: usize) -> usize {
        if j == 0 { 0 } else { 2 * j - 1 }
    }

    /// `δⱼ` (`δ₀ = 0`).
    fn heading(q: &[f64], j: usize) -> f64 {
        if j == 0 { 0.0 } else { q[2 * j] }
    }

    /// The heading corrections at the knots, rad (`δ₀ = 0` first).
    pub(crate) fn knot_headings(&self, q: &[f64]) -> Vec<f64> {
        (0..self.knots).map(|j| Self::heading(q, j)).collect()
    }

    /// `q` from the corrections at the knots ([`Self::knot_scales`],
    /// [`Self::knot_headings`], `δ₀` ignored) and the heading rate; `None` when the
    /// counts do not fit this basis.
    pub(crate) fn parameters_from(
        &self,
        scales: &[f64],
        headings: &[f64],
        rate: Option<f64>,
    ) -> Option<Vec<f64>> {
        if scales.len() != self.knots
            || headings.len() != self.knots
            || rate.is_some() != self.heading_rate
        {
            return None;
        }
        let mut q = vec![0.0; self.parameters()];
        for j in 0..self.knots {
            q[Self::scale_index(j)] = scales[j];
            if j >= 1 {
                q[2 * j] = headings[j];
            }
        }
        if let (Some(i), Some(c)) = (self.heading_rate_index(), rate) {
            q[i] = c;
        }
        Some(q)
    }

    /// The distance scale corrections at the knots.
    pub(crate) fn knot_scales(&self, q: &[f64]) -> Vec<f64> {
        (0..self.knots).map(|j| q[Self::scale_index(j)]).collect()
    }

    /// The indices of the knots' scale corrections in `q`.
    pub(crate) fn scale_indices(&self) -> Vec<usize> {
        (0..self.knots).map(Self::scale_index).collect()
    }

    /// The prior residuals' structure: pairs of parameter indices `(current, previous)`
    /// of each random-walk step, scale steps first (`s₀` alone: `None`), then headings
    /// (`δ₁` against the fixed `δ₀`: `None`).
    pub(crate) fn walks(&self) -> (Vec<Step>, Vec<Step>) {
        let scales = (0..self.knots)
            .map(|j| {
                (
                    Self::scale_index(j),
                    j.checked_sub(1).map(Self::scale_index),
                )
            })
            .collect();
        let headings = (1..self.knots)
            .map(|j| (2 * j, (j >= 2).then(|| 2 * (j - 1))))
            .collect();
        (scales, headings)
    }

    /// `Hⱼ(t)` of a beam.
    fn h(&self, basis: &BeamBasis, j: usize) -> Vector2<f64> {
        if j < basis.knot {
            self.full[j]
        } else {
            basis.partial[j - basis.knot]
        }
    }

    /// Beam `i` (the same beam as at construction) under the correction `q`.
    pub(crate) fn correct(&self, i: usize, beam: &PosedBeam, q: &[f64]) -> PosedBeam {
        let (p, delta) = self.corrected_position(i, q);
        let w = &beam.world_from_base;
        PosedBeam {
            world_from_base: Isometry3::from_parts(
                Translation3::new(p.x, p.y, w.translation.z),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), delta) * w.rotation,
            ),
            ..*beam
        }
    }

    /// Beam `i`'s base position `p'(t)` and heading correction `δ(t)` under `q`.
    pub(crate) fn corrected_position(&self, i: usize, q: &[f64]) -> (Vector2<f64>, f64) {
        let basis = &self.beams[i];
        let (k, f) = (basis.knot, basis.fraction);
        let delta = (1.0 - f) * Self::heading(q, k) + f * Self::heading(q, k + 1);
        let shift = (0..=k + 1).fold(Vector2::zeros(), |sum, j| {
            let h = self.h(basis, j);
            sum + q[Self::scale_index(j)] * h + Self::heading(q, j) * quarter(h)
        });
        (self.origin + basis.relative + shift, delta)
    }

    /// `∂e/∂q` of beam `i` from its residual's pose derivative `∂e/∂(x, y, θ)`, into
    /// `out` (length [`Self::parameters`]); returns how many leading entries can be
    /// non-zero (the knots after the beam's interval do not touch it). The correction
    /// is linear in `q`, so the row does not depend on it.
    pub(crate) fn row(&self, i: usize, pose: [f64; 3], out: &mut [f64]) -> usize {
        let basis = &self.beams[i];
        let position = Vector2::new(pose[0], pose[1]);
        let k = basis.knot;
        let used = (2 * (k + 1) + 1).min(out.len());
        for j in 0..=k + 1 {
            let h = self.h(basis, j);
            out[Self::scale_index(j)] = position.dot(&h);
            if j >= 1 {
                out[2 * j] = position.dot(&quarter(h));
            }
        }
        for entry in out.iter_mut().skip(used) {
            *entry = 0.0;
        }
        if k >= 1 {
            out[2 * k] += pose[2] * (1.0 - basis.fraction);
        }
        out[2 * (k + 1)] += pose[2] * basis.fraction;
        used
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{PlanarPose, beam_point_in_lidar};

    /// Beams along an exact circle of radius `r` at speed `v`, one every 10 ms.
    fn circle(r: f64, v: f64, seconds: f64) -> Vec<PosedBeam> {
        let n = (seconds * 100.0) as usize;
        (0..=n)
            .map(|i| {
                let t = i as f64 * 0.01;
                let phi = v * t / r;
                let pose = PlanarPose::new(r * phi.sin(), r * (1.0 - phi.cos()), phi);
                PosedBeam {
                    world_from_base: pose.world_from_base(),
                    point_in_lidar: beam_point_in_lidar(2.0, 0.3),
                    stamp_ns: (t * 1e9) as i64,
                }
            })
            .collect()
    }

    /// The heading of a planar pose.
    fn yaw(beam: &PosedBeam) -> f64 {
        beam.world_from_base.rotation.euler_angles().2
    }

    #[test]
    fn zero_correction_changes_nothing() {
        let beams = circle(1.8, 0.2, 20.0);
        let basis = TrajectoryBasis::new(&beams, 4.0).unwrap();
        let q = vec![0.0; basis.parameters()];
        for (i, b) in beams.iter().enumerate() {
            let c = basis.correct(i, b, &q);
            assert!(
                (c.world_from_base.translation.vector - b.world_from_base.translation.vector)
                    .norm()
                    < 1e-12
            );
            assert!(
                c.world_from_base
                    .rotation
                    .angle_to(&b.world_from_base.rotation)
                    < 1e-12
            );
        }
    }

    /// A heading drift `δ(t) = c t` and a scale `s` applied by the basis equal the path
    /// re-integrated exactly with them, to first order.
    #[test]
    fn heading_drift_and_scale_match_the_reintegrated_path() {
        let (r, v, seconds) = (1.8, 0.2, 20.0);
        let beams = circle(r, v, seconds);
        let spacing = 4.0;
        let basis = TrajectoryBasis::new(&beams, spacing).unwrap();
        let c = 2e-4; // rad/s: 4 mrad after 20 s
        let s = 0.01;
        let knots = basis.knot_headings(&vec![0.0; basis.parameters()]).len();
        let mut q = vec![s];
        for j in 1..knots {
            q.extend([s, c * spacing * j as f64]);
        }
        // The exact path: the same speed along the heading φ(t) + c t.
        let mut p = Vector2::zeros();
        let dt: f64 = 1e-4;
        let mut t = 0.0;
        for (i, b) in beams.iter().enumerate() {
            let target = b.stamp_ns as f64 * 1e-9;
            while t < target {
                let step = dt.min(target - t);
                let mid = t + step / 2.0;
                let heading = v * mid / r + c * mid;
                p += (1.0 + s) * v * step * Vector2::new(heading.cos(), heading.sin());
                t += step;
            }
            let corrected = basis.correct(i, b, &q);
            let got = corrected.world_from_base.translation.vector;
            let err = (Vector2::new(got.x, got.y) - p).norm();
            // First order: the neglected terms are s δ and δ²/2 of the distance.
            let delta = c * target;
            let distance = v * target;
            assert!(
                err < (s * delta + 0.5 * delta * delta) * distance + 2e-6,
                "{i}: {err}"
            );
            let expected = yaw(b) + c * target;
            assert!((yaw(&corrected) - expected).abs() < 1e-9, "{i}");
        }
    }

    /// `q` comes back from the knot values it is reported as, the rate included.
    #[test]
    fn parameters_round_trip_through_the_knot_values() {
        let beams = circle(1.8, 0.2, 20.0);
        let basis = TrajectoryBasis::new(&beams, 4.0)
            .unwrap()
            .with_heading_rate();
        let q: Vec<f64> = (0..basis.parameters())
            .map(|j| 1e-3 * (j as f64 + 1.0))
            .collect();
        let (scales, headings) = (basis.knot_scales(&q), basis.knot_headings(&q));
        let rate = basis.heading_rate_index().map(|i| q[i]);
        assert_eq!(basis.parameters_from(&scales, &headings, rate), Some(q));
        assert_eq!(basis.parameters_from(&scales, &headings, None), None);
        assert_eq!(basis.parameters_from(&scales[1..], &headings, rate), None);
    }

    /// The analytic row equals central differences of the corrected pose.
    #[test]
    fn row_matches_central_differences_of_the_pose() {
        let beams = circle(1.8, 0.2, 20.0);
        let basis = TrajectoryBasis::new(&beams, 3.0).unwrap();
        let m = basis.parameters();
        let q: Vec<f64> = (0..m).map(|j| 1e-3 * (j as f64 * 0.7).sin()).collect();
        // A made-up residual e = a·x + b·y + c·θ of the corrected pose.
        let pose_jacobian = [0.3, -0.8, 1.7];
        let e = |i: usize, q: &[f64]| {
            let w = basis.correct(i, &beams[i], q).world_from_base;
            pose_jacobian[0] * w.translation.x
                + pose_jacobian[1] * w.translation.y
                + pose_jacobian[2] * w.rotation.euler_angles().2
        };
        let mut row = vec![0.0; m];
        for i in [0, 150, 777, 1400, beams.len() - 1] {
            let used = basis.row(i, pose_jacobian, &mut row);
            for k in 0..m {
                let h = 1e-7;
                let (mut plus, mut minus) = (q.clone(), q.clone());
                plus[k] += h;
                minus[k] -= h;
                let numeric = (e(i, &plus) - e(i, &minus)) / (2.0 * h);
                assert!(
                    (row[k] - numeric).abs() < 1e-6,
                    "beam {i} q{k}: {} vs {numeric}",
                    row[k]
                );
                if k >= used {
                    assert_eq!(row[k], 0.0);
                }
            }
        }
    }
}
