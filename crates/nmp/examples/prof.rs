use nmp::ff::{LiftedPlant, StableInverse};
use std::time::Instant;
fn main() {
    let plant = nmp::plants::from_spec("stage-case8").unwrap();
    let r = nmp::traj::default_step();
    let tr = 5.0 * 400e-6;
    let t = Instant::now();
    let inv = StableInverse::new(plant.tf(), 5).unwrap();
    println!("inverse new {:?}", t.elapsed());
    let t = Instant::now();
    let g = inv.evaluate(&r, -107.0 * tr, tr, 50001, 5).unwrap();
    println!("evaluate {:?}", t.elapsed());
    let t = Instant::now();
    let _g1 = inv.evaluate(&r, -107.0 * tr, tr, 50001, 1).unwrap();
    println!("evaluate count1 {:?}", t.elapsed());
    let t = Instant::now();
    let _g2 = inv.evaluate(&r, -107.0 * tr, tr, 200, 5).unwrap();
    println!("evaluate {:?}", t.elapsed());
    let t = Instant::now();
    let l = LiftedPlant::new(plant.tf(), 400e-6).unwrap();
    println!("lifted new {:?}", t.elapsed());
    let t = Instant::now();
    let u = l.inputs(
        &g.data,
        140,
        &[1.6e-3, 0.0, 0.0, 0.0, 0.0],
        22.468085106382979,
    );
    println!("inputs {:?}", t.elapsed());
    let t = Instant::now();
    let y = l.nominal_output(&u, nalgebra::DVector::zeros(5));
    println!("nominal {:?} {}", t.elapsed(), y.0.len());
}
#[allow(dead_code)]
fn unused() {}
