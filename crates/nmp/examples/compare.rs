//! Every method on `stage-case8` in the 2-DOF loop, through the library: `cargo run --release
//! -p nmp --example compare`.

use nmp::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};
use nmp::ff::{Method, Problem};

fn main() -> Result<(), nmp::Error> {
    let plant = nmp::plants::from_spec("stage-case8")?;
    let step = nmp::traj::default_step();
    let problem = Problem::new(&plant, &step, 400e-6, None)?;
    let pid = design_pid(&plant, problem.ts(), DEFAULT_PHASE_MARGIN_DEG)?;
    let c = nmp::sim::compare::compare(&problem, &Method::ALL, &pid, None)?;
    for row in &c.rows {
        let m = &row.metrics;
        println!(
            "{:16} {:10.3e} m at the samples, {:10.3e} m at the frames",
            row.ff.method().name(),
            m.max_error_samples,
            m.max_error_frames
        );
    }
    for s in &c.skipped {
        println!("{:16} not applicable: {}", s.method.name(), s.reason);
    }
    Ok(())
}
