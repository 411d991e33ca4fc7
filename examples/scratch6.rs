use caldera::fluid::scenes;
fn main() {
    let mut sc = scenes::by_name("dam-break", 1).unwrap();
    sc.settings.workers = 1;
    let mut sim = sc.into_sim().unwrap();
    for _ in 0..320 {
        sim.step();
    }
    let p = sim.particles();
    let (x, y) = (p.x(), p.y());
    let n = x.len();
    let mut cells: std::collections::HashMap<(i32, i32), Vec<usize>> = Default::default();
    for i in 0..n {
        cells.entry(((x[i]).floor() as i32, (y[i]).floor() as i32)).or_default().push(i);
    }
    let mut pairs = 0usize;
    for i in 0..n {
        let (cx, cy) = (x[i].floor() as i32, y[i].floor() as i32);
        for dy in -1..=1 {
            for dx in -1..=1 {
                if let Some(v) = cells.get(&(cx + dx, cy + dy)) {
                    for &j in v {
                        if j > i {
                            let (ddx, ddy) = (x[j] - x[i], y[j] - y[i]);
                            if ddx * ddx + ddy * ddy < 1.0 {
                                pairs += 1;
                            }
                        }
                    }
                }
            }
        }
    }
    println!("particles {n} touching pairs {pairs} per particle {:.2}", pairs as f64 / n as f64);
}
