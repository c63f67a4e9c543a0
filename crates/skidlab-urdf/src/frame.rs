//! Minimal rigid-transform arithmetic (3x3 rotations as row-major arrays) for the URDF tree.

/// 3x3 matrix, row-major.
pub(crate) type Mat3 = [[f64; 3]; 3];
/// 3-vector.
pub(crate) type Vec3 = [f64; 3];

/// Identity rotation.
pub(crate) const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// URDF roll-pitch-yaw to rotation: R = Rz(yaw) Ry(pitch) Rx(roll) (fixed axes x, y, z).
pub(crate) fn rpy_to_matrix(rpy: Vec3) -> Mat3 {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

/// Matrix product a b.
pub(crate) fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    out
}

/// Transpose.
pub(crate) fn transpose(a: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = a[j][i];
        }
    }
    out
}

/// Matrix-vector product a v.
pub(crate) fn apply(a: &Mat3, v: Vec3) -> Vec3 {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

/// Dot product.
pub(crate) fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Euclidean norm.
pub(crate) fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}

/// Rigid transform: p_parent = rot p_child + trans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pose {
    pub rot: Mat3,
    pub trans: Vec3,
}

impl Pose {
    /// The identity transform.
    pub(crate) const IDENTITY: Pose = Pose {
        rot: IDENTITY,
        trans: [0.0; 3],
    };

    /// From URDF `xyz` and `rpy`.
    pub(crate) fn from_xyz_rpy(xyz: Vec3, rpy: Vec3) -> Pose {
        Pose {
            rot: rpy_to_matrix(rpy),
            trans: xyz,
        }
    }

    /// self ∘ other (first other, then self).
    pub(crate) fn compose(&self, other: &Pose) -> Pose {
        let t = apply(&self.rot, other.trans);
        Pose {
            rot: mul(&self.rot, &other.rot),
            trans: [
                t[0] + self.trans[0],
                t[1] + self.trans[1],
                t[2] + self.trans[2],
            ],
        }
    }

    /// Inverse transform.
    pub(crate) fn inverse(&self) -> Pose {
        let rt = transpose(&self.rot);
        let t = apply(&rt, self.trans);
        Pose {
            rot: rt,
            trans: [-t[0], -t[1], -t[2]],
        }
    }

    /// Maps a point of the child frame into the parent frame.
    pub(crate) fn point(&self, p: Vec3) -> Vec3 {
        let t = apply(&self.rot, p);
        [
            t[0] + self.trans[0],
            t[1] + self.trans[1],
            t[2] + self.trans[2],
        ]
    }
}

/// a + b.
pub(crate) fn add(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = *a;
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v += b[i][j];
        }
    }
    out
}

/// R I Rᵀ: a tensor given in a rotated frame, expressed in the outer frame.
pub(crate) fn rotate_tensor(r: &Mat3, i: &Mat3) -> Mat3 {
    mul(&mul(r, i), &transpose(r))
}

/// Parallel-axis term m (|d|² E − d dᵀ) of a point mass m at offset d.
pub(crate) fn parallel_axis(m: f64, d: Vec3) -> Mat3 {
    let dd = dot(d, d);
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            let e = if i == j { dd } else { 0.0 };
            *v = m * (e - d[i] * d[j]);
        }
    }
    out
}

/// a − b.
pub(crate) fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Leading principal minors of a symmetric 3x3 matrix (Sylvester's criterion: positive
/// definite iff all three are > 0).
pub(crate) fn leading_minors(a: &Mat3) -> [f64; 3] {
    let m1 = a[0][0];
    let m2 = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let m3 = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    [m1, m2, m3]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Mat3, b: &Mat3) -> bool {
        a.iter()
            .flatten()
            .zip(b.iter().flatten())
            .all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn rpy_matches_elementary_rotations() {
        let h = std::f64::consts::FRAC_PI_2;
        // Roll +90°: y -> z, z -> -y.
        let r = rpy_to_matrix([h, 0.0, 0.0]);
        let z = apply(&r, [0.0, 0.0, 1.0]);
        assert!((z[1] + 1.0).abs() < 1e-12 && z[0].abs() < 1e-12 && z[2].abs() < 1e-12);
        // Yaw +90°: x -> y.
        let r = rpy_to_matrix([0.0, 0.0, h]);
        let x = apply(&r, [1.0, 0.0, 0.0]);
        assert!((x[1] - 1.0).abs() < 1e-12 && x[0].abs() < 1e-12);
        // Composition order: R = Rz Ry Rx.
        let (a, b, c) = (0.3, -0.7, 1.1);
        let rx = rpy_to_matrix([a, 0.0, 0.0]);
        let ry = rpy_to_matrix([0.0, b, 0.0]);
        let rz = rpy_to_matrix([0.0, 0.0, c]);
        assert!(close(&rpy_to_matrix([a, b, c]), &mul(&rz, &mul(&ry, &rx))));
    }

    #[test]
    fn inverse_composes_to_identity() {
        let p = Pose::from_xyz_rpy([0.1, -0.2, 0.3], [0.4, 0.5, -0.6]);
        let q = p.compose(&p.inverse());
        assert!(close(&q.rot, &IDENTITY));
        assert!(norm(q.trans) < 1e-12);
    }

    #[test]
    fn sylvester_minors() {
        assert!(
            leading_minors(&IDENTITY)
                .iter()
                .all(|m| (*m - 1.0).abs() < 1e-15)
        );
        let bad = [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(leading_minors(&bad)[1] < 0.0);
    }
}
