use granrec::{bed::Bed, deposition, observer::{CaRule, Observer}, scene::Scene};
use glam::DVec2;
struct P(usize);
impl Observer for P {
    fn disk_released(&mut self, i: usize, at: DVec2) { if i == self.0 { println!("release {:?}", at / 0.01); } }
    fn disk_landed(&mut self, i: usize, at: DVec2) { if i == self.0 { println!("landed {:?}", at / 0.01); } }
    fn ca_step(&mut self, i: usize, rule: &CaRule, at: DVec2) { if i == self.0 { println!("{rule:?} -> {:?}", at / 0.01); } }
    fn disk_deposited(&mut self, _i: usize, _bed: &Bed) {}
}
fn main() {
    let mut s = Scene::default();
    s.theta_c_deg = 0.0;
    s.disks.count = 5000;
    let (bed, _) = deposition::deposit_ca(&s, &mut ()).unwrap();
    let d = s.diameter();
    let mut first = None;
    for i in bed.n_fixed..bed.len() {
        let p = bed.pos[i] / d;
        let l = ((p.y - 0.5) / 0.8660254037844386).round();
        let ey = p.y - (0.5 + l * 0.8660254037844386);
        let fx = p.x - 0.5 - l / 2.0;
        let ex = fx - fx.round();
        if ey.abs() > 1e-9 || ex.abs() > 1e-9 { println!("{} off lattice: {:?} layer {} ex {ex:e} ey {ey:e}", i - bed.n_fixed, p, l); first = Some(i - bed.n_fixed); break; }
    }
    if let Some(f) = first {
        s.disks.count = f as i64 + 1;
        let _ = deposition::deposit_ca(&s, &mut P(f)).unwrap();
    }
}
