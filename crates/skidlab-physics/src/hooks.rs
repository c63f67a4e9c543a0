//! Contact hook: the friction of every ground contact follows the terrain material under it.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};

use rapier3d::prelude::*;
use skidlab_core::TerrainMap;

/// Sets each ground manifold's friction to μ of the material at the manifold's mean contact
/// point, and (optionally) collapses a wheel's line contact to one point.
#[derive(Debug)]
pub(crate) struct TerrainHook {
    pub terrain: TerrainMap,
    /// While set, every ground contact is frictionless (settling onto the ground without
    /// locking in lateral pre-stress).
    pub frictionless: AtomicBool,
    /// Per wheel: the creep velocity (world, f32 bits) the wheel's contact point is asked to
    /// have relative to the ground, −v_creep F / (μ N) from the previous step's friction F.
    pub creep: [[AtomicU32; 3]; 4],
    /// The ground's colliders (one: the plane's cuboid, a ramp's or a step's compound, or a
    /// grid's mesh, which reaches the ground's edge).
    pub ground: Vec<ColliderHandle>,
    pub wheels: [ColliderHandle; 4],
    pub collapse_wheel_contacts: bool,
}

impl PhysicsHooks for TerrainHook {
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        let (c1, c2) = (context.collider1, context.collider2);
        let ground_first = self.ground.contains(&c1);
        if !ground_first && !self.ground.contains(&c2) {
            return;
        }
        let other = if ground_first { c2 } else { c1 };
        let wheel = self.wheels.iter().position(|w| *w == other);
        let is_wheel = wheel.is_some();
        // Rapier drives (v1 − v2)·t to −tangent_velocity·t.
        let creep_sign = if ground_first { 1.0 } else { -1.0 };
        let creep = wheel.map(|k| {
            let c = &self.creep[k];
            let f = |i: usize| f32::from_bits(c[i].load(Ordering::Relaxed));
            Vector::new(f(0), f(1), f(2)) * creep_sign
        });
        let Some(m) = context.rigid_mut() else {
            return;
        };
        let n = m.solver_contacts.len();
        if n == 0 {
            return;
        }
        // Inside the hook the anchors are world points (rapier docs of `SolverContact`).
        let mut a1 = Vector::ZERO;
        let mut a2 = Vector::ZERO;
        let mut dist = 0.0;
        for sc in m.solver_contacts.iter() {
            a1 += sc.anchor1;
            a2 += sc.anchor2;
            dist += sc.dist;
        }
        let inv = 1.0 / n as Real;
        let (a1, a2, dist) = (a1 * inv, a2 * inv, dist * inv);
        let p = (a1 + a2) * 0.5;
        *m.friction = if self.frictionless.load(Ordering::Relaxed) {
            0.0
        } else {
            self.terrain.friction_at(p.x as f64, p.y as f64).0 as Real
        };
        if let Some(v) = creep {
            for sc in m.solver_contacts.iter_mut() {
                sc.tangent_velocity = v;
            }
        }
        if is_wheel && self.collapse_wheel_contacts && n > 1 {
            m.solver_contacts.truncate(1);
            if let Some(sc) = m.solver_contacts.first_mut() {
                sc.anchor1 = a1;
                sc.anchor2 = a2;
                sc.dist = dist;
            }
        }
    }
}
