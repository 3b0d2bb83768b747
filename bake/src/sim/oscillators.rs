//! Uncoupled damped oscillators in closed form: the exact linear dynamics behind the
//! modal chain (`sim::chain`) and the synthetic portraits (`crate::synthetic`).

/// The oscillators: q̈_i = −ω_i²(q_i − c_i) − 2ζω_i q̇_i, with c the force's rest state.
#[derive(Clone, Debug)]
pub struct Oscillators {
    pub omega: Vec<f64>,
    pub zeta: f64,
}

impl Oscillators {
    /// Exact state after `t` seconds from (q, v), relative to rest `c`.
    pub fn evolve(&self, q: &[f64], v: &[f64], c: &[f64], t: f64) -> (Vec<f64>, Vec<f64>) {
        let mut qo = Vec::with_capacity(q.len());
        let mut vo = Vec::with_capacity(q.len());
        for i in 0..q.len() {
            let w = self.omega[i];
            let z = self.zeta;
            let wd = w * (1.0 - z * z).sqrt();
            let x0 = q[i] - c[i];
            let v0 = v[i];
            let decay = (-z * w * t).exp();
            let (s, co) = (wd * t).sin_cos();
            let a = x0;
            let b = (v0 + z * w * x0) / wd;
            let x = decay * (a * co + b * s);
            let xv = decay * ((-z * w) * (a * co + b * s) + (-a * wd * s + b * wd * co));
            qo.push(x + c[i]);
            vo.push(xv);
        }
        (qo, vo)
    }
}
