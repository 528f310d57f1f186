//! A bounded random-mutation fuzz of the case loader: mutated versions of every case file (and
//! random `--set` overrides) must load or be refused with an error, never panic. Runs for about
//! three seconds with a fixed seed, so CI is repeatable.

use rand::{Rng, SeedableRng};
use std::time::{Duration, Instant};

const TOKENS: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "-0.0",
    "nan",
    "inf",
    "\"x\"",
    "true",
    "[]",
    "[1.0]",
    "[0.0, 0.0, 0.0]",
    "{}",
    "=",
    "[[",
    "]]",
    "\n",
    "#",
    ".",
    "\"",
    "1e-300",
    "rk4",
    "\"none\"",
    "[[walls]]\nname = \"w\"\nside = \"top\"\n",
    "[[check]]\nquantity = \"t\"\nmax = 1\n",
];
const KEYS: &[&str] = &[
    "time.t_end",
    "time.cfl",
    "time.integrator",
    "discretisation.dx",
    "discretisation.h_over_dx",
    "discretisation.skin",
    "fluid.nu",
    "fluid.rho0",
    "fluid.u_ref",
    "fluid.gravity",
    "fluid.blocks",
    "initial.perturb",
    "initial.seed",
    "initial.flow",
    "scheme.shifting",
    "scheme.diffusion",
    "scheme.shift_n",
    "scheme.max_shift",
    "domain.min",
    "domain.max",
    "domain.periodic",
    "output.every",
    "walls",
    "diagnostics.probes",
    "name",
];

#[test]
fn mutated_cases_never_panic_the_loader() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(2026);
    let bases: Vec<String> = std::fs::read_dir("cases")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    let t0 = Instant::now();
    let (mut tries, mut loaded) = (0u64, 0u64);
    while t0.elapsed() < Duration::from_secs(3) {
        let base = &bases[rng.gen_range(0..bases.len())];
        let mut text: Vec<char> = base.chars().collect();
        for _ in 0..rng.gen_range(1..4) {
            if text.is_empty() {
                break;
            }
            let at = rng.gen_range(0..text.len());
            match rng.gen_range(0..3) {
                0 => {
                    let end = (at + rng.gen_range(1..12)).min(text.len());
                    text.drain(at..end);
                }
                1 => {
                    let tok: Vec<char> = TOKENS[rng.gen_range(0..TOKENS.len())].chars().collect();
                    text.splice(at..at, tok);
                }
                _ => {
                    let end = (at + rng.gen_range(1..6)).min(text.len());
                    let tok: Vec<char> = TOKENS[rng.gen_range(0..TOKENS.len())].chars().collect();
                    text.splice(at..end, tok);
                }
            }
        }
        let text: String = text.into_iter().collect();
        let sets: Vec<String> = (0..rng.gen_range(0..3))
            .map(|_| {
                format!(
                    "{}={}",
                    KEYS[rng.gen_range(0..KEYS.len())],
                    TOKENS[rng.gen_range(0..TOKENS.len())]
                )
            })
            .collect();
        let r = std::panic::catch_unwind(|| deltafish::setup::from_toml(&text, "fuzz", &sets).map(|c| c.to_toml()));
        match r {
            Ok(Ok(_)) => loaded += 1,
            Ok(Err(e)) => assert!(!e.to_string().is_empty()),
            Err(_) => panic!("the loader panicked on\n{text}\nwith --set {sets:?}"),
        }
        tries += 1;
    }
    eprintln!("fuzz: {tries} mutated cases, {loaded} loaded, none panicked");
    assert!(tries > 1000);
}
