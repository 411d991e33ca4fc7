//! Reactions between particles and the terrain, between frames' jobs on one worker: hot particles
//! melt terrain pixels (ice) into particles, settled solid particles bake into the wall bitmap.
//! Returns the dirty rectangle, from which the caller updates the collision field incrementally,
//! so the terrain really changes while the fluid runs. Touches only the wall bitmap and the given
//! particle fields; never the field itself.

use glam::Vec2;

use super::reactions::{TerrainRule, chance_draw};
use crate::field::DistanceField;
use crate::fluid::particles::{FLAG_DELETE, NewParticle};
use crate::fluid::set_bits::{above_masks, equal_masks, flag_masks, set_indices};
use crate::terrain::{Rect, WallMap, material};

/// The particle fields the pass reads and writes.
pub(crate) struct Fields<'a> {
    pub x: &'a [f32],
    pub y: &'a [f32],
    pub material: &'a [u8],
    pub id: &'a [u32],
    pub temp: &'a mut [f32],
    pub flags: &'a mut [u8],
}

/// Runs every terrain rule over the particles in index order. New particles go to `spawns`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run(
    rules: &[TerrainRule],
    radius: &[f32],
    frame: u64,
    wall: &mut WallMap,
    field: &DistanceField,
    p: Fields,
    spawns: &mut Vec<NewParticle>,
    spawn_room: usize,
    (masks, deleted): (&mut Vec<u64>, &mut Vec<u64>),
) -> Rect {
    let mut dirty = Rect::EMPTY;
    let (w, h) = (wall.width() as i64, wall.height() as i64);
    for (ri, rule) in rules.iter().enumerate() {
        match *rule {
            TerrainRule::Melt { terrain, above, into, cost } => {
                if p.temp.is_empty() {
                    continue;
                }
                // The pixels that can melt, bounded (this rule only frees pixels, so the box
                // stays true through the pass): a hot particle whose pixels in reach (below)
                // miss it has nothing to melt, which the box tells before the field's sample
                // (on mixed, most hot particles are settled rock far from the ice; their
                // samples were half the pass: effects job, 2 workers, in-process alternation,
                // -0.03 to -0.05 ms).
                let ext = wall.extent_of(terrain);
                if ext.is_empty() {
                    continue;
                }
                let (ex0, ey0, ex1, ey1) = (ext.x0 as f32, ext.y0 as f32, ext.x1 as f32, ext.y1 as f32);
                // The candidates 64 at a time (see `set_bits::flag_masks`); the deleted ones
                // taken anew for each rule, as an earlier rule may have deleted some.
                above_masks(&p.temp[..p.x.len().min(p.temp.len())], above, masks);
                flag_masks(p.flags, FLAG_DELETE, deleted);
                for i in set_indices(masks.iter().zip(deleted.iter()).map(|(&hot, &gone)| hot & !gone)) {
                    let r = radius[p.material[i] as usize];
                    let pos = Vec2::new(p.x[i], p.y[i]);
                    let reach = r + 1.0;
                    let boxed = ((pos.x + reach).floor() >= ex0)
                        & ((pos.x - reach).floor() < ex1)
                        & ((pos.y + reach).floor() >= ey0)
                        & ((pos.y - reach).floor() < ey1);
                    if !boxed {
                        continue;
                    }
                    if field.sample(pos) < -(r + 1.5) {
                        continue;
                    }
                    let (x0, x1) = ((pos.x - reach).floor() as i64, (pos.x + reach).floor() as i64);
                    let (y0, y1) = ((pos.y - reach).floor() as i64, (pos.y + reach).floor() as i64);
                    'pixels: for py in y0.max(0)..=y1.min(h - 1) {
                        for px in x0.max(0)..=x1.min(w - 1) {
                            let (ux, uy) = (px as usize, py as usize);
                            if wall.get(ux, uy) != terrain {
                                continue;
                            }
                            let c = Vec2::new(px as f32 + 0.5, py as f32 + 0.5);
                            if c.distance_squared(pos) > reach * reach {
                                continue;
                            }
                            if spawns.len() >= spawn_room {
                                break 'pixels;
                            }
                            dirty = dirty.union(&wall.set(ux, uy, material::FREE));
                            spawns.push(NewParticle::at(c, into));
                            p.temp[i] -= cost;
                            if p.temp[i] <= above {
                                break 'pixels;
                            }
                        }
                    }
                }
            }
            TerrainRule::Bake { material: m, terrain, chance } => {
                equal_masks(&p.material[..p.x.len()], m, masks);
                flag_masks(p.flags, FLAG_DELETE, deleted);
                for i in set_indices(masks.iter().zip(deleted.iter()).map(|(&of, &gone)| of & !gone)) {
                    // The draw first: it is cheaper than the field's sample, and most fail it.
                    // (Particles that a pixel baked under are absorbed when that pixel is laid,
                    // by the caller, so a failed draw misses none.)
                    if chance_draw(p.id[i], frame, 200 + ri as u32) >= chance {
                        continue;
                    }
                    let r = radius[m as usize];
                    let pos = Vec2::new(p.x[i], p.y[i]);
                    let depth = field.sample(pos);
                    if depth > 0.0 {
                        // Inside the wall already (put there by the game): the terrain absorbs it.
                        p.flags[i] |= FLAG_DELETE;
                        continue;
                    }
                    if depth < -(r + 0.5) {
                        continue;
                    }
                    let (px, py) = (pos.x.floor() as i64, pos.y.floor() as i64);
                    if px < 0 || py < 0 || px >= w || py >= h || wall.get(px as usize, py as usize) != material::FREE {
                        continue;
                    }
                    dirty = dirty.union(&wall.set(px as usize, py as usize, terrain));
                    p.flags[i] |= FLAG_DELETE;
                }
            }
        }
    }
    dirty
}
