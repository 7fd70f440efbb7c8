use granrec::{
    cd::{CdStats, Solver, settle},
    observer::{CdContactView, CdStepView, Observer},
    scene::{Method, Scene},
};
struct P {
    prev: Vec<CdContactView>,
    k: usize,
    prevpos: Vec<glam::DVec2>,
    prevv: Vec<glam::DVec2>,
}
impl Observer for P {
    fn wants_cd_contacts(&self) -> bool {
        true
    }
    fn cd_step(&mut self, v: &CdStepView) {
        self.k += 1;
        if !v.converged {
            println!(
                "step {} sweeps {} converged {} residual {:.2e}",
                self.k, v.sweeps, v.converged, v.residual
            );
        }
        if let Some(c) = v
            .contacts
            .iter()
            .filter(|c| c.gap < -1e-4)
            .max_by(|a, b| (-a.gap).total_cmp(&-b.gap))
        {
            if self.k < 70 {
                println!(
                    "step {}: overlap {:.3e} d between {} and {:?}",
                    self.k,
                    -c.gap / 0.01,
                    c.a,
                    c.b
                );
                let was = self.prev.iter().find(|p| p.a == c.a && p.b == c.b);
                println!(
                    "   previous step: {:?}",
                    was.map(|p| (p.gap / 0.01, p.rn, p.status))
                );
                if let granrec::bed::Other::Body(j) = c.b {
                    println!(
                        "   prev pos a {:?} b {:?}, prev vel a {:?} |{}| b {:?}",
                        self.prevpos[c.a] / 0.01,
                        self.prevpos[j] / 0.01,
                        self.prevv[c.a],
                        self.prevv[c.a].length(),
                        self.prevv[j]
                    );
                }
            }
        }
        self.prev = v.contacts.to_vec();
        self.prevpos = v.bed.pos.clone();
        self.prevv = v.velocities.to_vec();
    }
}
fn main() {
    let mut s = Scene::default();
    s.cd.relaxation = std::env::var("RELAX")
        .map(|v| v.parse().unwrap())
        .unwrap_or(1.0);
    s.method = Method::CaRelax;
    s.theta_c_deg = 30.0;
    s.disks.count = 80;
    s.box_.width_d = 10.0;
    s.release.seed = 5;
    let (mut bed, _) = granrec::deposition::deposit_ca(&s, &mut ()).unwrap();
    let mut solver = Solver::new(&s, &bed);
    let mut stats = CdStats::default();
    let mut p = P {
        prev: vec![],
        k: 0,
        prevpos: vec![],
        prevv: vec![],
    };
    settle(
        &mut solver,
        &mut bed,
        &mut stats,
        s.release.rest_speed,
        1.0,
        &mut p,
    )
    .unwrap();
}
