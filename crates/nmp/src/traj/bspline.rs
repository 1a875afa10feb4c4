//! Clamped B-splines with derivatives (Cox-de Boor; The NURBS Book, algorithms A2.1 and A2.3).

/// A clamped B-spline basis of degree `p` on `[a, b]` with `interior` uniform interior knots.
#[derive(Debug, Clone, PartialEq)]
pub struct BSplineBasis {
    degree: usize,
    knots: Vec<f64>,
}

impl BSplineBasis {
    /// The basis; `b > a`.
    pub fn clamped_uniform(a: f64, b: f64, degree: usize, interior: usize) -> Self {
        let mut knots = vec![a; degree + 1];
        for i in 1..=interior {
            knots.push(a + (b - a) * i as f64 / (interior + 1) as f64);
        }
        knots.extend(std::iter::repeat_n(b, degree + 1));
        BSplineBasis { degree, knots }
    }

    /// Number of basis functions (coefficients).
    pub fn len(&self) -> usize {
        self.knots.len() - self.degree - 1
    }

    /// Whether there are no basis functions.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Degree.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// The knot vector.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    fn span(&self, t: f64) -> usize {
        let p = self.degree;
        let n = self.len() - 1;
        if t >= self.knots[n + 1] {
            return n;
        }
        if t <= self.knots[p] {
            return p;
        }
        let mut lo = p;
        let mut hi = n + 1;
        let mut mid = (lo + hi) / 2;
        while t < self.knots[mid] || t >= self.knots[mid + 1] {
            if t < self.knots[mid] {
                hi = mid;
            } else {
                lo = mid;
            }
            mid = (lo + hi) / 2;
        }
        mid
    }

    /// The derivatives `0..=d` of every basis function at `t`, as `out[k][j]` (`k`-th
    /// derivative of function `j`), zero outside the `p+1` functions that are nonzero there.
    pub fn derivatives(&self, t: f64, d: usize) -> Vec<Vec<f64>> {
        let p = self.degree;
        let u = &self.knots;
        let span = self.span(t);
        let mut ndu = vec![vec![0.0; p + 1]; p + 1];
        let mut left = vec![0.0; p + 1];
        let mut right = vec![0.0; p + 1];
        ndu[0][0] = 1.0;
        for j in 1..=p {
            left[j] = t - u[span + 1 - j];
            right[j] = u[span + j] - t;
            let mut saved = 0.0;
            for r in 0..j {
                ndu[j][r] = right[r + 1] + left[j - r];
                let temp = ndu[r][j - 1] / ndu[j][r];
                ndu[r][j] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            ndu[j][j] = saved;
        }
        let mut ders = vec![vec![0.0; p + 1]; d + 1];
        for j in 0..=p {
            ders[0][j] = ndu[j][p];
        }
        let mut a = vec![vec![0.0; p + 1]; 2];
        for r in 0..=p {
            let (mut s1, mut s2) = (0usize, 1usize);
            a[0][0] = 1.0;
            for k in 1..=d.min(p) {
                let mut dv = 0.0;
                let rk = r as i64 - k as i64;
                let pk = p - k;
                if r >= k {
                    a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                    dv = a[s2][0] * ndu[rk as usize][pk];
                }
                let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
                let j2 = if (r as i64 - 1) <= pk as i64 {
                    k - 1
                } else {
                    p - r
                };
                for j in j1..=j2 {
                    let idx = (rk + j as i64) as usize;
                    a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                    dv += a[s2][j] * ndu[idx][pk];
                }
                if r <= pk {
                    a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                    dv += a[s2][k] * ndu[r][pk];
                }
                ders[k][r] = dv;
                std::mem::swap(&mut s1, &mut s2);
            }
        }
        let mut f = p as f64;
        for (k, row) in ders.iter_mut().enumerate().take(d.min(p) + 1).skip(1) {
            for v in row.iter_mut() {
                *v *= f;
            }
            f *= (p - k) as f64;
        }
        let mut out = vec![vec![0.0; self.len()]; d + 1];
        for k in 0..=d {
            for j in 0..=p {
                out[k][span - p + j] = ders[k][j];
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partition_of_unity_and_derivatives() {
        let b = BSplineBasis::clamped_uniform(-1.0, 2.0, 5, 3);
        assert_eq!(b.len(), 9);
        for &t in &[-1.0, -0.3, 0.5, 1.99, 2.0] {
            let d = b.derivatives(t, 3);
            let s: f64 = d[0].iter().sum();
            assert!((s - 1.0).abs() < 1e-14, "{t}: {s}");
            for (k, row) in d.iter().enumerate().skip(1) {
                assert!(row.iter().sum::<f64>().abs() < 1e-10, "{t} {k}");
            }
        }
        // coefficients 0..m-1 = Greville abscissae reproduce the identity: Σ g_j B_j(t) = t
        let p = 5;
        let g: Vec<f64> = (0..b.len())
            .map(|j| b.knots()[j + 1..j + 1 + p].iter().sum::<f64>() / p as f64)
            .collect();
        for &t in &[-0.7, 0.1, 1.3] {
            let d = b.derivatives(t, 1);
            let v: f64 = d[0].iter().zip(&g).map(|(a, c)| a * c).sum();
            let dv: f64 = d[1].iter().zip(&g).map(|(a, c)| a * c).sum();
            assert!(
                (v - t).abs() < 1e-13 && (dv - 1.0).abs() < 1e-12,
                "{t}: {v} {dv}"
            );
        }
    }
}
