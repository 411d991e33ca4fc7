use caldera::fluid::{Sim, scenes};
fn surface_floor(sim: &Sim) -> (f32, f32, usize) {
    let p = sim.particles();
    let mut ys: Vec<f32> = (0..p.len()).filter(|&i| p.x()[i] >= 112.0 && p.x()[i] < 144.0).map(|i| p.y()[i]).collect();
    ys.sort_by(|a, b| a.total_cmp(b));
    let n = ys.len();
    (ys[n / 100], ys[n - 1], n)
}
fn band(sim: &Sim, y0: f32, y1: f32) -> f32 {
    let p = sim.particles();
    (0..p.len()).filter(|&i| p.y()[i] >= y0 && p.y()[i] < y1).count() as f32 / (32.0 * (y1 - y0))
}
fn main() {
    let dp: f32 = std::env::var("DPUSH").ok().map_or(0.2, |v| v.parse().unwrap());
    let rd: f32 = std::env::var("REST").ok().map_or(0.9, |v| v.parse().unwrap());
    let mut s = scenes::by_name("deep-pool", 1).unwrap();
    s.settings.workers = 2;
    s.settings.pressure.density_push = dp;
    s.settings.pressure.rest_density = rd;
    s.particles.truncate(32 * 26);
    let mut sh = s.into_sim().unwrap();
    for _ in 0..600 {
        sh.step();
    }
    let (su, fl, _) = surface_floor(&sh);
    let shd = band(&sh, su + 3.0, fl - 2.0);
    let mut s = scenes::by_name("deep-pool", 1).unwrap();
    s.settings.workers = 2;
    s.settings.pressure.density_push = dp;
    s.settings.pressure.rest_density = rd;
    let mut d = s.into_sim().unwrap();
    for _ in 0..1500 {
        d.step();
    }
    let (su2, fl2, n) = surface_floor(&d);
    let h = fl2 - su2 + 1.0;
    let t = (fl2 - su2) / 10.0;
    println!(
        "DPUSH {dp}: shallow interior {shd:.3}/px2; deep height {h:.1} expected {:.1}; deep top {:.3} bottom {:.3} mid {:.3}",
        n as f32 / (32.0 * shd),
        band(&d, su2, su2 + t),
        band(&d, fl2 - t, fl2 + 1.0),
        band(&d, su2 + 4.0 * t, su2 + 6.0 * t)
    );
}
