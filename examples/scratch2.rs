use caldera::fluid::{MaterialTable, Sim, SimSettings, scenes};
fn main() {
    let depth: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let frames: usize = std::env::args().nth(2).map_or(600, |s| s.parse().unwrap());
    let env = |k: &str, d: f32| std::env::var(k).ok().map_or(d, |v| v.parse().unwrap());
    let mut st = SimSettings::default();
    st.workers = 1;
    st.stiffness = env("STIFF", st.stiffness);
    st.pair_damping = env("DAMP", st.pair_damping);
    st.bias.grow = env("GROW", st.bias.grow);
    st.bias.gain = env("GAIN", st.bias.gain);
    st.pressure.density_push = env("DPUSH", st.pressure.density_push);
    st.pressure.iterations = env("ITERS", st.pressure.iterations as f32) as u32;
    st.pressure.omega = env("OMEGA", st.pressure.omega);
    st.cell_size = env("CELL", st.cell_size);
    st.hard_core = env("HARD", st.hard_core);
    st.soft_overlap = env("SOFT", st.soft_overlap);
    st.bias.shrink = env("SHRINK", st.bias.shrink);
    st.gravity.y = env("G", st.gravity.y);
    st.substeps = env("SUB", 1.0) as u32;
    let wall = scenes::closed_box(64, 256);
    let mut sim = Sim::new(wall, MaterialTable::water_only(), st).unwrap();
    sim.spawn_many(&scenes::block_from_bottom(56 * depth, 56, 4.5, 251.5, 1.0, 0)).unwrap();
    for f in 0..frames {
        sim.step();
        if f % (frames / 12) == 0 || f + 1 == frames {
            let s = sim.stats();
            let p = sim.particles();
            let ymin = p.y().iter().cloned().fold(f32::MAX, f32::min);
            let b: f32 = p.bias().iter().cloned().fold(0.0, f32::max);
            let mut fast: Vec<(f32, usize)> = (0..p.len()).map(|i| (p.vel(i).length(), i)).collect();
            fast.sort_by(|a, b| b.0.total_cmp(&a.0));
            for &(v, i) in fast.iter().take(3) {
                print!(
                    "[{i} at ({:.2},{:.2}) v=({:.3},{:.3}) |{v:.3}| b={:.2}] ",
                    p.x()[i],
                    p.y()[i],
                    p.vel(i).x,
                    p.vel(i).y,
                    p.bias()[i]
                );
            }
            println!();
            println!(
                "f{f:4} vmax {:.3} ke/n {:.5} top {:.2} (ideal {:.2}) bias_max {b:.2}",
                s.max_speed,
                s.kinetic_energy / s.particles as f64,
                ymin,
                251.5 - (depth - 1) as f32
            );
        }
    }
}
