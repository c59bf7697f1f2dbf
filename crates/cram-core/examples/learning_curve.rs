//! Print the learning curve of the paper's experiment for one controller.
//!
//! `cargo run --release --example learning_curve -- E 100` (schemes A–F, `model_based`, `motor_pd` or `pd`,
//! or the path of an experiment file ending in `.toml`).
//! A third argument `bits` prints every trial's metrics whole, at full precision, to check that
//! a change keeps every bit of the results.

use cram_core::experiment::ExperimentConfig;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map_or("E", String::as_str);
    let trials: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    let bits = args.get(3).is_some_and(|s| s == "bits");
    let config = match which {
        path if path.ends_with(".toml") => {
            let text = std::fs::read_to_string(path).expect("a readable experiment file");
            ExperimentConfig::from_toml(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
        }
        // A scheme's label, a baseline's preset ("model_based", "motor_pd", …), or a former
        // preset name ("pd").
        s => ExperimentConfig::preset(s).expect("A-F, model_based, motor_pd, pd, another preset or a .toml file"),
    };
    let mut learner = config.build().expect("valid config");
    let start = std::time::Instant::now();
    for k in 1..=trials {
        let m = learner.run_trial(None);
        if bits {
            // `Debug` prints every field, each float in its shortest round-trip form.
            println!("{which} {k} {m:?}");
            continue;
        }
        if k <= 10 || k % 10 == 0 || k == trials {
            println!(
                "{which} trial {k:4}: rms {:.3e} m  peak {:.3e} m  vel {:.3e} m/s  vib {:.3e}  torque {:.3} inc {:.3e} peak {:.1}  cells {}  |w| {:.3}  {}",
                m.rms_tip_error,
                m.peak_tip_error,
                m.rms_tip_velocity_error,
                m.residual_vibration,
                m.rms_torque,
                m.rms_torque_increment,
                m.peak_torque,
                m.stored_cells,
                m.weight_norm,
                m.status.message().unwrap_or("ok")
            );
        }
    }
    eprintln!("{trials} trials in {:.2} s", start.elapsed().as_secs_f64());
}
