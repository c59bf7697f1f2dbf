use cram_core::trajectory::*;
#[test]
fn explore() {
    let c = CatchingTask::paper();
    let ph = [(0.0, 0.5), (0.5, 5.25), (5.25, 5.55), (5.55, 7.55)];
    for (a, b) in ph {
        let mut pa = [0.0f64; 2]; let mut pv = [0.0f64; 2]; let mut pj = [0.0f64;2];
        let n = ((b - a) / 1e-5) as usize;
        for k in 0..=n { let t = a + k as f64 * 1e-5; let d = c.sample(t); let j = c.jerk(t);
            for i in 0..2 { pa[i] = pa[i].max(d.theta_ddot[i].abs()); pv[i] = pv[i].max(d.theta_dot[i].abs()); pj[i] = pj[i].max(j[i].abs()); } }
        println!("[{a},{b}] peak acc {:.4?} rate {:.4?} jerk {:.4?}", pa, pv, pj);
    }
}
