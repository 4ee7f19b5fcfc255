//! The predicted stages of a horizon at one held speed, filled incrementally.
//!
//! With the speed held (the exp-decay predictor of eqs. 18-19, a held request), a horizon's
//! predicted stages differ only in the requested wheel torque. Everything of a control that
//! depends on the speed and EM1's torque alone (EM1's machine point, ST1's output, the sun's
//! damage) is computed once per speed. An in-gear control's EM2 side depends on the request only
//! through the torque ST2 must deliver ([`Em1Side::st2_needed_nm`]): per speed and gear an
//! [`Em2Screen`] tells, without solving ST2's loss row, the needed torques past EM2's motoring
//! limit (left infeasible) and those under its generating limit (EM2's point and the pinion's
//! side there are computed once per speed); the others are solved by
//! [`Speed4eAtSpeed::complete_draw`](lifedrive_powertrain::Speed4eAtSpeed::complete_draw),
//! `complete` without the fields a table does not read. Every value is computed by the same
//! functions as [`StageBuilder::fill`], so the tables are the same bits
//! (`tests::held_equals_fill`).

use lifedrive_powertrain::{Em1Side, Em2Range, Em2Screen, Infeasible, St2Gear, WheelRequest};

use super::{Entry, PinionCycles, Side, Stage, StageBuilder};
use crate::{EmsError, Shortfall};

/// The per-speed state of [`StageBuilder::fill_held`] (buffers reused, no allocation after the
/// first speed).
#[derive(Debug, Default)]
pub(crate) struct HeldSpeed {
    /// The wheel speed and step duration it holds (bits), if any.
    key: Option<(u64, u64)>,
    /// EM1's limits at that speed.
    limits: (f64, f64),
    /// The EM1 grid of the speed: torque, EM1 side (or `None` if infeasible) and sun side.
    grid: Vec<(f64, Option<Em1Side>, Side)>,
    /// Per gear (first, second): the bounds that place EM2 without solving ST2's loss row,
    /// the pinion's side at EM2's generating limit and its load cycles at EM2's speed (`None`
    /// when the gear is closed).
    screens: [Option<(Em2Screen, Side, PinionCycles)>; 2],
}

impl HeldSpeed {
    /// Forgets the speed (the next fill resolves it again).
    pub(crate) fn clear(&mut self) {
        self.key = None;
    }
}

impl StageBuilder<'_> {
    /// [`StageBuilder::fill`] for a predicted stage at the speed of the previous call (or a new
    /// one), reusing what depends on the speed alone and screening EM2's limits (module docs).
    /// The same entries, machine speeds, limits and shortfall
    /// as `fill`, bit for bit; a non-finite value or an unusual speed (EM1 over its speed or
    /// limits) is handed to `fill`, whose error names it.
    ///
    /// # Errors
    /// As [`StageBuilder::fill`].
    pub(crate) fn fill_held(
        &mut self,
        held: &mut HeldSpeed,
        request: &WheelRequest,
        dt_s: f64,
        out: &mut Stage,
    ) -> Result<Option<Shortfall>, EmsError> {
        let w = request.speed_rad_s;
        let key = (w.to_bits(), dt_s.to_bits());
        // The slice may have been moved by a `fill` since (the builder is shared).
        let resolved = held.key == Some(key) && self.slice.wheel_speed_rad_s().to_bits() == key.0;
        if !resolved && !self.hold(held, w, dt_s)? {
            return self.fill(request, dt_s, out);
        }
        let n = self.layout.grid_len();
        out.request = *request;
        out.undelivered_nm = 0.0;
        out.dt_s = dt_s;
        out.entries.clear();
        out.entries.resize(self.layout.count(), Entry::INFEASIBLE);
        out.forget_front();
        self.kinetic(w, out);
        let (t_min, _) = held.limits;
        let torque = request.torque_nm;
        let slice = &self.slice;
        let mut feasible = 0usize;
        let mut battery_min_w = f64::INFINITY;
        let mut speeds = [0.0; 3];
        let mut points = 1u64;
        let scale = self.beta_scaling.factor(dt_s);
        let mut non_finite = false;
        // Neutral: EM1's torque depends on the request, so it is evaluated as in `fill`.
        let closing = slice.em1_torque_for_wheel_torque(torque + slice.neutral_drag_torque_nm());
        match slice.operating_point(torque, closing.max(t_min), St2Gear::Neutral) {
            Ok(p) => {
                speeds[0] = p.em1.speed_rad_s;
                let energy_j = p.battery_power_w() * dt_s;
                non_finite |= !energy_j.is_finite();
                let e = &mut out.entries[0];
                *e = Entry {
                    em1_torque_nm: p.em1.torque_nm,
                    energy_j,
                    ..Entry::INFEASIBLE
                };
                let sun = self.sun_side(p.em1.torque_nm, p.em1.speed_rad_s, dt_s);
                let pinion = self.pinion_side(0.0, 0.0, dt_s);
                non_finite |= self.assess_entry(e, sun, pinion, scale).is_some();
                feasible += 1;
            }
            Err(Infeasible::BatteryDischargeAboveMax { power_w, .. }) => {
                battery_min_w = battery_min_w.min(power_w);
            }
            Err(_) => {}
        }
        for (g, gear) in [St2Gear::First, St2Gear::Second].into_iter().enumerate() {
            // A closed gear (EM2 over its speed) has no screen.
            let Some((screen, at_min_pinion, cycles)) = held.screens[g] else {
                continue;
            };
            let base = 1 + g * n;
            let entries = out.entries.get_mut(base..base + n).unwrap_or_default();
            // First the operating points (EM2's torque and the battery power), then the
            // fatigue of the feasible ones: two short loops the compiler keeps in registers.
            let mut any = false;
            for (e, (t, em1, _)) in entries.iter_mut().zip(&held.grid) {
                let Some(em1) = em1 else {
                    continue;
                };
                let point = match screen.range(em1.st2_needed_nm(torque)) {
                    // `complete` would refuse it: the entry stays infeasible.
                    Em2Range::PastMax => continue,
                    Em2Range::AtMin => slice
                        .complete_at_em2_min(em1, &screen)
                        .map(|power_w| (screen.at_min().torque_nm, power_w)),
                    Em2Range::Solve => slice.complete_draw(torque, em1, &screen).map(|p| {
                        // EM2's speed is the gear's at this speed (`cycles`' and `at_min`'s).
                        debug_assert_eq!(p.em2_speed_rad_s.to_bits(), cycles.speed_bits());
                        (p.em2_torque_nm, p.battery_power_w)
                    }),
                };
                points += 1;
                match point {
                    Ok((em2_torque_nm, power_w)) => {
                        let energy_j = power_w * dt_s;
                        speeds[0] = em1.point.speed_rad_s;
                        any = true;
                        non_finite |= !energy_j.is_finite();
                        // The other fields are still `Entry::INFEASIBLE`'s; the second loop
                        // writes the fatigue's.
                        e.em1_torque_nm = *t;
                        e.energy_j = energy_j;
                        e.em2_torque_nm = em2_torque_nm;
                        feasible += 1;
                    }
                    Err(Infeasible::BatteryDischargeAboveMax { power_w, .. }) => {
                        battery_min_w = battery_min_w.min(power_w);
                    }
                    Err(_) => {}
                }
            }
            if !any {
                continue;
            }
            speeds[usize::from(gear.index())] = at_min_pinion.speed_rad_s;
            // The pinion's side at EM2's generating limit was computed once per speed.
            let at_min_bits = screen.at_min().torque_nm.to_bits();
            for (e, (_, _, sun)) in entries.iter_mut().zip(&held.grid) {
                // A finite energy is a point of the first loop (a non-finite one goes to `fill`).
                if !e.is_feasible() {
                    continue;
                }
                let t2 = e.em2_torque_nm;
                let pinion = if t2.to_bits() == at_min_bits {
                    at_min_pinion
                } else {
                    self.pinion_side_at(t2, &cycles)
                };
                non_finite |= self.assess_entry(e, *sun, pinion, scale).is_some();
            }
        }
        self.operating_points += points;
        out.machine_speeds_rad_s = speeds;
        if non_finite {
            // The slow path names the first bad value exactly as the offline tables would.
            held.clear();
            return self.fill(request, dt_s, out);
        }
        if feasible > 0 {
            return Ok(self.finish(out));
        }
        if self.drive {
            // Driven with the most the powertrain delivers: `fill`'s search, on the slow path.
            return self.fill(request, dt_s, out);
        }
        Ok(Some(self.shortfall(request, battery_min_w)?))
    }

    /// Resolves `held` at wheel speed `w` and step `dt_s`: EM1's grid with its EM1 and sun
    /// sides. `false` when EM1 has no limits at this speed (over-speed), a stage `fill` handles.
    fn hold(&mut self, held: &mut HeldSpeed, w: f64, dt_s: f64) -> Result<bool, EmsError> {
        held.key = None;
        if self.slice.wheel_speed_rad_s().to_bits() != w.to_bits() {
            self.slice.set_wheel_speed(w)?;
        }
        let Ok((t_min, t_max)) = self.slice.em1_torque_limits_nm() else {
            return Ok(false);
        };
        held.limits = (t_min, t_max);
        held.grid.clear();
        let n = self.layout.grid_len();
        let torques = std::iter::once(t_min)
            .chain(
                self.multiples
                    .iter()
                    .copied()
                    .filter(|&t| t > t_min && t < t_max),
            )
            .chain((t_max > t_min).then_some(t_max));
        for t in torques.take(n) {
            let em1 = self.slice.em1_side(t).ok();
            let sun = em1.map_or_else(Side::default, |e| {
                self.sun_side(e.point.torque_nm, e.point.speed_rad_s, dt_s)
            });
            held.grid.push((t, em1, sun));
        }
        for (g, gear) in [St2Gear::First, St2Gear::Second].into_iter().enumerate() {
            held.screens[g] = self.slice.em2_screen(gear).map(|screen| {
                let p = screen.at_min();
                let pinion = self.pinion_side(p.torque_nm, p.speed_rad_s, dt_s);
                (screen, pinion, self.pinion_cycles(p.speed_rad_s, dt_s))
            });
        }
        held.key = Some((w.to_bits(), dt_s.to_bits()));
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use lifedrive_mpc::DecayTable;
    use lifedrive_powertrain::WheelRequest;

    use super::*;
    use crate::settings::{BetaScaling, FlankAccounting, StaticLimits};
    use crate::{Ems, EmsSettings};

    /// Every float of a stage as bits (`==` would equate 0.0 and -0.0 and fail on NaN).
    fn bits(s: &Stage) -> Vec<u64> {
        let mut v = vec![
            s.dt_s.to_bits(),
            s.overload.to_bits(),
            u64::from(s.limit_bound),
        ];
        v.extend(
            s.em2_kinetic_j
                .iter()
                .chain(&s.machine_speeds_rad_s)
                .map(|x| x.to_bits()),
        );
        let r = s.request;
        v.extend([r.speed_rad_s, r.torque_nm, r.power_w, r.force_n].map(f64::to_bits));
        for e in &s.entries {
            v.extend(
                [
                    e.em1_torque_nm,
                    e.energy_j,
                    e.sun_damage,
                    e.pinion_damage,
                    e.em2_torque_nm,
                    e.sun_bending,
                    e.pinion_bending,
                    e.fatigue_sq,
                ]
                .map(f64::to_bits),
            );
            v.extend([u64::from(e.over_limits), u64::from(e.pareto)]);
        }
        v.push(s.undelivered_nm.to_bits());
        // The listed front, with its length (and `u64::MAX` when not listed).
        let front = s.pareto_controls();
        v.push(front.map_or(u64::MAX, |f| f.len() as u64));
        v.extend(front.into_iter().flatten().map(|&c| u64::from(c)));
        v
    }

    /// The incremental fill gives the same stage as `fill`, bit for bit, over horizons of
    /// decaying requests at held speeds (standstill, town, motorway, past EM1's top speed),
    /// requests past the motors and tiny ones, under several conventions.
    #[test]
    fn held_equals_fill() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../maps/speed4e");
        let mut settings = [EmsSettings::default(), EmsSettings::default()];
        settings[1].conventions.flanks = FlankAccounting::WorseFlank;
        settings[1].conventions.beta_scaling = BetaScaling::PerSecond;
        settings[1].static_limits = StaticLimits::BestAdmissible;
        let table = DecayTable::paper();
        let mut compared = (0, 0);
        // The second settings also drive unfollowable requests (9000 N m is one).
        for (i, settings) in settings.into_iter().enumerate() {
            let mut ems = Ems::from_dir(dir, settings).unwrap();
            if i == 1 {
                ems = ems.with_on_unfollowable(crate::OnUnfollowable::Drive);
            }
            let vehicle = ems.powertrain().vehicle();
            let (mut slow, mut fast) = (ems.builder().unwrap(), ems.builder().unwrap());
            let mut held = HeldSpeed::default();
            for speed_m_s in [0.0, 3.7, 13.9, 36.1, 80.0] {
                for m0 in [
                    -2500.0, -900.0, -40.0, 0.0, 1e-300, 55.0, 450.0, 1600.0, 9000.0,
                ] {
                    for dt in [1.0, 0.5] {
                        for ahead in 0..6 {
                            let torque_nm = table.predict(m0, ahead, dt);
                            let w = speed_m_s / vehicle.wheel_radius_m;
                            let request = WheelRequest {
                                speed_rad_s: w,
                                torque_nm,
                                power_w: torque_nm * w,
                                force_n: torque_nm / vehicle.wheel_radius_m,
                            };
                            let (mut a, mut b) = (Stage::default(), Stage::default());
                            let ra = slow.fill(&request, dt, &mut a);
                            let rb = fast.fill_held(&mut held, &request, dt, &mut b);
                            assert_eq!(format!("{ra:?}"), format!("{rb:?}"), "{request:?}");
                            assert_eq!(bits(&a), bits(&b), "{request:?} dt {dt}");
                            compared.0 += 1;
                            compared.1 += usize::from(a.feasible_count() > 0);
                        }
                    }
                }
            }
        }
        // The comparison covered feasible stages, not only refused ones.
        assert!(compared.1 > compared.0 / 2, "{compared:?}");
    }
}
