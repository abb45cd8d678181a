//! Exact Euclidean distance transform (Felzenszwalb and Huttenlocher, 2012): for every
//! cell, the distance to the nearest cell of a set, in two passes of 1-D lower envelopes.

/// Metres from each cell's centre to the nearest flagged cell's centre (infinite when
/// none is flagged). `flags` is row-major, `nx` by `nz`.
pub fn distance_to_set(flags: &[bool], nx: usize, nz: usize, cell: f64) -> Vec<f32> {
    const INF: f64 = 1e20;
    let mut d: Vec<f64> = flags.iter().map(|&f| if f { 0.0 } else { INF }).collect();
    let n = nx.max(nz);
    let (mut f, mut out) = (vec![0.0; n], vec![0.0; n]);
    let (mut v, mut z) = (vec![0usize; n], vec![0.0; n + 1]);
    for ix in 0..nx {
        for iz in 0..nz {
            f[iz] = d[iz * nx + ix];
        }
        envelope(&f[..nz], &mut out[..nz], &mut v, &mut z);
        for iz in 0..nz {
            d[iz * nx + ix] = out[iz];
        }
    }
    for iz in 0..nz {
        let row = &mut d[iz * nx..(iz + 1) * nx];
        f[..nx].copy_from_slice(row);
        envelope(&f[..nx], &mut out[..nx], &mut v, &mut z);
        row.copy_from_slice(&out[..nx]);
    }
    d.iter()
        .map(|&s| {
            if s >= INF / 2.0 {
                f32::INFINITY
            } else {
                (s.sqrt() * cell) as f32
            }
        })
        .collect()
}

/// The 1-D squared distance transform of sampled function `f` into `out`.
fn envelope(f: &[f64], out: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let meet = |q: usize, p: usize| {
        ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q - p) as f64)
    };
    for q in 1..n {
        let mut s = meet(q, v[k]);
        // z[0] is -inf, so this stops at k = 0 for any finite s.
        while s <= z[k] {
            k -= 1;
            s = meet(q, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let dq = q as f64 - p as f64;
        *o = dq * dq + f[p];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force() {
        let (nx, nz) = (23, 17);
        let mut flags = vec![false; nx * nz];
        for &i in &[0usize, 40, 200, 201, 390] {
            flags[i] = true;
        }
        let d = distance_to_set(&flags, nx, nz, 0.1);
        for (i, &got) in d.iter().enumerate() {
            let (x, z) = ((i % nx) as f64, (i / nx) as f64);
            let want = (0..nx * nz)
                .filter(|&j| flags[j])
                .map(|j| ((j % nx) as f64 - x).hypot((j / nx) as f64 - z))
                .fold(f64::INFINITY, f64::min)
                * 0.1;
            assert!(
                (got as f64 - want).abs() < 1e-5,
                "cell {i}: {got} vs {want}"
            );
        }
        assert!(
            distance_to_set(&[false; 4], 2, 2, 1.0)
                .iter()
                .all(|v| v.is_infinite())
        );
    }
}
