#[path = "../tests/common/mod.rs"]
#[allow(dead_code)]
mod common;
use nmp::Zpk;
use nmp::ff::{Method, Problem, design};
use nmp::plants::{Plant, Units};
use num_complex::Complex64;
fn pair(m: f64, z: f64, neg: bool) -> [Complex64; 2] {
    let w = 10f64.powf(m);
    let re = z * w * if neg { -1.0 } else { 1.0 };
    let im = w * (1.0 - z * z).sqrt();
    [Complex64::new(re, im), Complex64::new(re, -im)]
}
fn main() {
    let mut p = vec![];
    p.extend(pair(2.221915315190052, 0.1, true));
    p.extend(pair(1.867092732927164, 0.6693832051081375, true));
    p.extend(pair(3.300624751519149, 0.35381021467909785, true));
    p.push(Complex64::new(-10f64.powf(2.3271302864389196), 0.0));
    let mut z = vec![];
    z.extend(pair(1.358053556734398, 0.3, false));
    z.extend(pair(1.4509563385679904, 0.3, false));
    z.push(Complex64::new(10.0, 0.0));
    let zpk = Zpk::new(z, p, 1.0).unwrap();
    let dc = zpk.eval(Complex64::new(0.0, 0.0)).re;
    let zpk = Zpk::new(zpk.zeros().to_vec(), zpk.poles().to_vec(), 1.0 / dc).unwrap();
    let plant = Plant::from_zpk("r", "r", Units::default(), zpk).unwrap();
    let r = nmp::traj::default_step();
    let problem = Problem::new(&plant, &r, 400e-6, None).unwrap();
    let cpmi = design(Method::Cpmi, &problem).unwrap();
    eprintln!("cpmi spread {:.2e}", common::spread(&problem, &cpmi));
    match design(Method::Pptc, &problem) {
        Ok(ff) => eprintln!("pptc ok spread {:.2e}", common::spread(&problem, &ff)),
        Err(e) => eprintln!("pptc: {e}"),
    }
}
