//! A Gaussian mixture over CIELAB colours, fitted as GrabCut does (Rother et al. 2004):
//! each weighted sample goes to its most likely component, then each component takes the
//! mean and full covariance of its samples; a few rounds. The covariance is floored so a
//! model learned from a single flat superpixel still tolerates grain.

/// Components per model (GrabCut uses 5; superpixel means are smoother than pixels).
pub(super) const COMPONENTS: usize = 4;
/// Added to each covariance's diagonal (CIELAB units squared).
const FLOOR: f64 = 9.0;
const ROUNDS: usize = 3;

#[derive(Clone, Copy, Debug)]
struct Component {
    log_weight: f64,
    mean: [f64; 3],
    /// Inverse covariance and log(1 / sqrt((2 pi)^3 det)).
    inv: [[f64; 3]; 3],
    log_norm: f64,
}

/// A fitted mixture (empty when it had no samples).
#[derive(Clone, Debug, Default)]
pub(super) struct Gmm {
    components: Vec<Component>,
}

impl Gmm {
    /// Fits to `samples` (colour, weight); samples of weight <= 0 are left out.
    pub fn fit(samples: &[([f32; 3], f32)]) -> Gmm {
        let pts: Vec<([f64; 3], f64)> = samples
            .iter()
            .filter(|s| s.1 > 0.0)
            .map(|(c, w)| ([c[0] as f64, c[1] as f64, c[2] as f64], *w as f64))
            .collect();
        if pts.is_empty() {
            return Gmm::default();
        }
        // Start: split by lightness into equal-weight bands (deterministic).
        let mut order: Vec<usize> = (0..pts.len()).collect();
        order.sort_by(|&a, &b| pts[a].0[0].total_cmp(&pts[b].0[0]));
        let total: f64 = pts.iter().map(|p| p.1).sum();
        let k = COMPONENTS.min(pts.len());
        let mut assign = vec![0usize; pts.len()];
        let mut acc = 0.0;
        for &i in &order {
            assign[i] = ((acc / total * k as f64) as usize).min(k - 1);
            acc += pts[i].1;
        }
        let mut gmm = Gmm::estimate(&pts, &assign, k);
        for _ in 1..ROUNDS {
            for (i, p) in pts.iter().enumerate() {
                assign[i] = gmm.best_component(&p.0);
            }
            gmm = Gmm::estimate(&pts, &assign, k);
        }
        gmm
    }

    fn estimate(pts: &[([f64; 3], f64)], assign: &[usize], k: usize) -> Gmm {
        let mut w = vec![0f64; k];
        let mut m = vec![[0f64; 3]; k];
        for (p, &a) in pts.iter().zip(assign) {
            w[a] += p.1;
            for (md, pd) in m[a].iter_mut().zip(&p.0) {
                *md += p.1 * pd;
            }
        }
        let mut cov = vec![[[0f64; 3]; 3]; k];
        for (mc, &wc) in m.iter_mut().zip(&w) {
            if wc > 0.0 {
                for v in mc.iter_mut() {
                    *v /= wc;
                }
            }
        }
        for (p, &a) in pts.iter().zip(assign) {
            let d = [p.0[0] - m[a][0], p.0[1] - m[a][1], p.0[2] - m[a][2]];
            for r in 0..3 {
                for s in 0..3 {
                    cov[a][r][s] += p.1 * d[r] * d[s];
                }
            }
        }
        let total: f64 = w.iter().sum();
        let components = (0..k)
            .filter(|&c| w[c] > 0.0)
            .map(|c| {
                let mut s = cov[c];
                for (r, row) in s.iter_mut().enumerate() {
                    for v in row.iter_mut() {
                        *v /= w[c];
                    }
                    row[r] += FLOOR;
                }
                let (inv, det) = invert(&s);
                Component {
                    log_weight: (w[c] / total).ln(),
                    mean: m[c],
                    inv,
                    log_norm: -0.5 * (det.ln() + 3.0 * (2.0 * std::f64::consts::PI).ln()),
                }
            })
            .collect();
        Gmm { components }
    }

    fn component_log(c: &Component, x: &[f64; 3]) -> f64 {
        let d = [x[0] - c.mean[0], x[1] - c.mean[1], x[2] - c.mean[2]];
        let mut q = 0.0;
        for r in 0..3 {
            for s in 0..3 {
                q += d[r] * c.inv[r][s] * d[s];
            }
        }
        c.log_weight + c.log_norm - 0.5 * q
    }

    fn best_component(&self, x: &[f64; 3]) -> usize {
        let mut best = (f64::NEG_INFINITY, 0);
        for (k, c) in self.components.iter().enumerate() {
            let v = Gmm::component_log(c, x);
            if v > best.0 {
                best = (v, k);
            }
        }
        best.1
    }

    pub fn is_empty(&self) -> bool {
        self.components.is_empty()
    }

    /// log p(x) under the mixture (very low when the mixture is empty).
    pub fn log_likelihood(&self, x: [f32; 3]) -> f32 {
        let x = [x[0] as f64, x[1] as f64, x[2] as f64];
        let mut best = f64::NEG_INFINITY;
        let mut logs = [0f64; COMPONENTS];
        for (k, c) in self.components.iter().enumerate() {
            logs[k] = Gmm::component_log(c, &x);
            best = best.max(logs[k]);
        }
        if !best.is_finite() {
            return -1e3;
        }
        let s: f64 = logs[..self.components.len()]
            .iter()
            .map(|l| (l - best).exp())
            .sum();
        (best + s.ln()) as f32
    }
}

/// Inverse and determinant of a symmetric positive definite 3 x 3 matrix.
fn invert(m: &[[f64; 3]; 3]) -> ([[f64; 3]; 3], f64) {
    let c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    let c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    let c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    let det = (m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02).max(1e-9);
    let inv = [
        [
            c00 / det,
            (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / det,
            (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / det,
        ],
        [
            c01 / det,
            (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det,
            (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / det,
        ],
        [
            c02 / det,
            (m[0][1] * m[2][0] - m[0][0] * m[2][1]) / det,
            (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det,
        ],
    ];
    (inv, det)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mixture_prefers_the_colours_it_was_fitted_to() {
        let grey: Vec<([f32; 3], f32)> = (0..50)
            .map(|i| ([50.0 + (i % 5) as f32, (i % 3) as f32 - 1.0, 0.0], 1.0))
            .collect();
        let green: Vec<([f32; 3], f32)> = (0..50)
            .map(|i| ([60.0 + (i % 4) as f32, -40.0, 30.0 + (i % 3) as f32], 1.0))
            .collect();
        let road = Gmm::fit(&grey);
        let grass = Gmm::fit(&green);
        let x = [52.0, 0.0, 0.5];
        assert!(road.log_likelihood(x) > grass.log_likelihood(x) + 10.0);
        let y = [61.0, -40.0, 31.0];
        assert!(grass.log_likelihood(y) > road.log_likelihood(y) + 10.0);
        assert!(Gmm::fit(&[]).is_empty());
        // One sample still gives a usable model (the floor keeps it from collapsing).
        let one = Gmm::fit(&[([50.0, 0.0, 0.0], 3.0)]);
        assert!(one.log_likelihood([50.0, 0.0, 0.0]).is_finite());
    }
}
