use granrec::{cd, observer::{CdStepView, CdSweepView, Observer}, scene::{Method, Scene}};
struct P { res: Vec<f64>, printed: usize }
impl Observer for P {
    fn wants_cd_sweeps(&self) -> bool { true }
    fn cd_sweep(&mut self, v: &CdSweepView) { self.res.push(v.residual); }
    fn cd_step(&mut self, v: &CdStepView) {
        if !v.converged && self.printed < 2 {
            self.printed += 1;
            println!("step {} unconverged; residuals:", v.step);
            for (i, r) in self.res.iter().enumerate() { if i % 10 == 0 || i < 12 { println!("  {i} {r:.3e}"); } }
        }
        self.res.clear();
    }
}
fn main() {
    let mut s = Scene::default();
    s.method = Method::Cd; s.theta_c_deg = 40.0; s.disks.count = 40;
    let (_bed, st) = cd::deposit(&s, &mut P { res: vec![], printed: 0 }).unwrap();
    println!("{st:?}");
}
