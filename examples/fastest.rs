use deltafish::case::Case;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let sets: Vec<String> = a[2..].to_vec();
    let case = Case::load(std::path::Path::new(&a[1]), &sets).unwrap();
    let mut s = deltafish::run::build(&case);
    let mut t_out = 0.0278;
    while s.t < case.time.t_end {
        deltafish::integrator::step(&mut s, t_out).unwrap();
        if s.t >= t_out - 1e-12 {
            t_out += 0.0278;
            let nf = s.parts.n_fluid;
            let (i, u) = (0..nf).map(|i| (i, s.parts.u[i].norm())).fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
            let n_fast = (0..nf).filter(|&i| s.parts.u[i].norm() > 0.5).count();
            println!("t={:.3} umax={:.3} at {:?} p={:.1} class={:?} lam={:.3} n_fast={}", s.t, u, s.parts.x[i], s.parts.p[i], s.parts.class[i], s.parts.lambda[i], n_fast);
        }
    }
}
