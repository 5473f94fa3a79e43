//! The Gauss–Newton step restricted to the directions the data constrain: for a
//! registration whose geometry leaves a direction free (a corridor along its length),
//! the step along that direction is left at zero rather than driven by noise.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// The Gauss–Newton step of `H Δ = −g` (3 parameters) taken only along the
/// eigen-directions of the scaled Hessian `S H S / n` whose eigenvalue is at least
/// `min_eigenvalue`, `S = scale` (units made comparable, e.g. an angle times a lever),
/// `n = count` (the residuals, so the threshold is per residual).
///
/// ```
/// use nalgebra::{Matrix3, Vector3};
/// // x constrained, y not: the step moves x alone.
/// let h = Matrix3::from_diagonal(&Vector3::new(4.0, 0.0, 4.0));
/// let g = Vector3::new(-8.0, 1.0, 4.0);
/// let step = scantwin_core::lsq::truncated_step(&h, &g, &Matrix3::identity(), 1.0, 0.5);
/// assert!((step - Vector3::new(2.0, 0.0, -1.0)).norm() < 1e-12);
/// ```
pub fn truncated_step(
    h: &Matrix3<f64>,
    g: &Vector3<f64>,
    scale: &Matrix3<f64>,
    count: f64,
    min_eigenvalue: f64,
) -> Vector3<f64> {
    // In scaled coordinates u = S⁻¹ x: H_u = S H S, g_u = S g.
    let h_u = scale * h * scale / count;
    let g_u = scale * g / count;
    let eigen = SymmetricEigen::new(h_u);
    let mut step_u = Vector3::zeros();
    for k in 0..3 {
        let lambda = eigen.eigenvalues[k];
        if lambda >= min_eigenvalue {
            let v = eigen.eigenvectors.column(k);
            step_u -= v * (v.dot(&g_u) / lambda);
        }
    }
    scale * step_u
}
