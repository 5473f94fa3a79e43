//! The least-squares problem over the three mount angles, for the LM solver.

use levenberg_marquardt::LeastSquaresProblem;
use nalgebra::{DVector, Dyn, Matrix3, Owned, U3, Vector3};

use super::{PointPair, PointToPlane};
use crate::frames::MountAngles;

/// The residual terms of one association.
#[derive(Debug, Clone)]
pub(crate) enum Terms {
    /// Point-to-plane (one residual a term).
    Plane(Vec<PointToPlane>),
    /// Point-pair (three residuals a term).
    Pair(Vec<PointPair>),
}

impl Terms {
    pub(crate) fn len(&self) -> usize {
        match self {
            Terms::Plane(t) => t.len(),
            Terms::Pair(t) => t.len(),
        }
    }

    /// Residuals per term.
    pub(crate) fn arity(&self) -> usize {
        match self {
            Terms::Plane(_) => 1,
            Terms::Pair(_) => 3,
        }
    }

    /// Stamp of each term's query beam.
    pub(crate) fn stamps_ns(&self) -> Vec<i64> {
        match self {
            Terms::Plane(t) => t.iter().map(|t| t.a.stamp_ns).collect(),
            Terms::Pair(t) => t.iter().map(|t| t.a.stamp_ns).collect(),
        }
    }

    /// The terms whose index passes `keep`.
    pub(crate) fn filter(&self, keep: impl Fn(usize) -> bool) -> Terms {
        match self {
            Terms::Plane(t) => Terms::Plane(
                t.iter()
                    .enumerate()
                    .filter(|(i, _)| keep(*i))
                    .map(|(_, t)| *t)
                    .collect(),
            ),
            Terms::Pair(t) => Terms::Pair(
                t.iter()
                    .enumerate()
                    .filter(|(i, _)| keep(*i))
                    .map(|(_, t)| *t)
                    .collect(),
            ),
        }
    }

    /// Every residual (unweighted), term by term.
    pub(crate) fn residuals(&self, angles: &MountAngles, lever: &Vector3<f64>) -> Vec<f64> {
        let rotation: Matrix3<f64> = *angles.rotation().matrix();
        match self {
            Terms::Plane(t) => t.iter().map(|t| t.residual(&rotation, lever)).collect(),
            Terms::Pair(t) => t
                .iter()
                .flat_map(|t| <[f64; 3]>::from(t.residual(&rotation, lever)))
                .collect(),
        }
    }

    /// The Jacobian rows (unweighted), in residual order.
    pub(crate) fn jacobian_rows(&self, angles: &MountAngles) -> Vec<[f64; 3]> {
        match self {
            Terms::Plane(t) => t.iter().map(|t| t.jacobian(angles).into()).collect(),
            Terms::Pair(t) => t
                .iter()
                .flat_map(|t| {
                    let j = t.jacobian(angles);
                    [0, 1, 2].map(|r| [j[(r, 0)], j[(r, 1)], j[(r, 2)]])
                })
                .collect(),
        }
    }
}

/// Weighted least squares over (α, β, γ): residual `i` is `√w_i · r_i`.
pub(crate) struct MountProblem<'a> {
    pub(crate) terms: &'a Terms,
    /// One weight per residual.
    pub(crate) weights: &'a [f64],
    pub(crate) lever: Vector3<f64>,
    pub(crate) angles: MountAngles,
}

impl LeastSquaresProblem<f64, Dyn, U3> for MountProblem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U3>;
    type ParameterStorage = Owned<f64, U3>;

    fn set_params(&mut self, x: &Vector3<f64>) {
        self.angles = MountAngles::from_array([x[0], x[1], x[2]]);
    }

    fn params(&self) -> Vector3<f64> {
        Vector3::from(self.angles.to_array())
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let r = self.terms.residuals(&self.angles, &self.lever);
        Some(DVector::from_iterator(
            r.len(),
            r.iter().zip(self.weights).map(|(r, w)| r * w.sqrt()),
        ))
    }

    fn jacobian(&self) -> Option<nalgebra::Matrix<f64, Dyn, U3, Owned<f64, Dyn, U3>>> {
        let rows = self.terms.jacobian_rows(&self.angles);
        let mut j = nalgebra::MatrixXx3::<f64>::zeros(rows.len());
        for (i, (row, w)) in rows.iter().zip(self.weights).enumerate() {
            let s = w.sqrt();
            for k in 0..3 {
                j[(i, k)] = row[k] * s;
            }
        }
        Some(j)
    }
}
