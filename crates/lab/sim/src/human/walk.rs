//! The volunteer's body each physics step: the slot, the walk that keeps their hand at the bar, and the arm's spring-damper force on the bar's end.

use super::*;

impl Human {
    /// One physics step: the slot moves towards the chosen one no faster than they
    /// walk sideways, the body walks to keep their hand at the bar's end plus their
    /// lead, and the arm's spring–damper gives the force on the bar's end.
    ///
    /// Why it is long: one physics step of the volunteer's body in its causal order
    /// (the slot, what they see late, their internal model bridging the delay, the
    /// walk, the arm's force), each step a numbered block that reads the ones before.
    pub fn update_body(&mut self, pair: &Pair, map: &Map, dt: f64, rng: &mut ChaCha8Rng) {
        let lim = self.limits();
        // 1. The slot: a critically damped approach to the target, rate-limited.
        let radius = (pair.slot_at(self.slot_beta) - pair.wrist()).norm().max(0.5);
        let max_rate = lim.sideways_mps / radius;
        let wn = 2.0;
        let acc = wn * wn * (self.slot_target - self.slot_beta) - 2.0 * wn * self.slot_rate;
        self.slot_rate = (self.slot_rate + acc * dt).clamp(-max_rate, max_rate);
        self.slot_beta = (self.slot_beta + self.slot_rate * dt).clamp(BETA_BEHIND, BETA_SIDE);
        // They do not walk away from the bar: the slot stays within 0.3 rad of it.
        self.slot_beta = self.slot_beta.clamp(pair.beta - 0.3, pair.beta + 0.3);
        // 2. What they see, τ late.
        let slot = pair.slot_at(self.slot_beta);
        // The slot moves with the robot (seen late) and round it by their own plan
        // (known now): only the first part is seen.
        let slot_v = pair.slot_velocity(self.slot_beta, 0.0);
        let own_v = pair.slot_velocity(self.slot_beta, self.slot_rate) - slot_v;
        let pair_v = pair.pose.vector_to_world(Vec2::new(pair.velocity[0], 0.0));
        // The bar's end where the robot holds it for their slot (not where their own
        // force has pushed it: that they feel, they do not chase it).
        let mut expected = pair.clone();
        expected.beta = self.slot_beta;
        expected.beta_rate = self.slot_rate;
        let now_seen = Seen {
            slot,
            slot_v,
            pair_v,
            pair_w: pair.velocity[1],
            slot_beta: self.slot_beta,
            hand: expected.hand(),
            hand_v: expected.hand_velocity(),
        };
        self.history.push_back(now_seen);
        let delay = (self.traits.reaction_delay_s / dt).round() as usize;
        while self.history.len() > delay + 1 {
            self.history.pop_front();
        }
        let seen = self.history.front().copied().unwrap_or(now_seen);
        let (sv_seen, pv_seen) = (seen.slot_v + own_v, seen.pair_v);
        let tau = (self.history.len() - 1) as f64 * dt;
        // Their internal model bridges their delay: where the slot and the bar's end are now.
        // Where the slot is now: the robot's part extrapolated, their own part known.
        let s_pred = seen.slot + seen.slot_v * tau + (pair.slot_at(self.slot_beta) - pair.slot_at(seen.slot_beta));
        // The bar's motion in the hand is felt (proprioception), faster than it is seen.
        let felt_k = self.history.len().saturating_sub(1 + (HAPTIC_DELAY_S / dt).round() as usize);
        let felt = self.history.get(felt_k).copied().unwrap_or(now_seen);
        let felt_tau = (self.history.len() - 1 - felt_k) as f64 * dt;
        let hand_pred = felt.hand + felt.hand_v * felt_tau;
        // 3. Intention: how much to lead the object (patience as before).
        // Their internal model turns the pair's seen heading on by its seen rate over
        // their delay and the time their force takes to act: they steer by where the
        // pair will be heading, not where it headed.
        let ahead = seen.pair_w * (tau + INTENT_S);
        let (c, sn) = (ahead.cos(), ahead.sin());
        let pv_pred = Vec2::new(c * pv_seen.x - sn * pv_seen.y, sn * pv_seen.x + c * pv_seen.y);
        let e = self.desired_velocity - pv_pred;
        let speed = self.traits.preferred_speed_mps;
        if e.norm() > 0.5 * speed {
            self.against_s += dt;
        } else {
            self.against_s = (self.against_s - dt).max(0.0);
        }
        let m = 1.0 + ((self.against_s - self.traits.patience_s) / 3.0).clamp(0.0, 1.0);
        let k = self.traits.arm_stiffness_n_m.max(1.0);
        let f_des = saturate(e * self.traits.force_gain * m, self.traits.strength_n);
        let (al, ac) = (pair.bar_direction(), Vec2::new(-pair.bar_direction().y, pair.bar_direction().x));
        let lead_now = al * (f_des.dot(&al) / k) + ac * (f_des.dot(&ac) * ARM_ANISOTROPY / k);
        // People modulate their force smoothly (a bandwidth of a hertz or so).
        self.lead += (lead_now - self.lead) * (dt / INTENT_S).min(1.0);
        let lead = self.lead;
        // 4. Walk: follow the slot, lead, keep off walls — and round the robot, never
        // through it: a target on the far side is approached along the arc around it.
        let centre = pair.pose.position();
        let target = detour_around(centre, pair.cfg.robot_radius_m + self.body.radius + 0.15, self.body.position, s_pred + lead);
        // They catch up on their slot at most CATCH_UP_MPS faster than it moves.
        let catch_up = |v: Vec2| if v.norm() > CATCH_UP_MPS { v * (CATCH_UP_MPS / v.norm()) } else { v };
        let mut v_cmd = match self.footpath {
            // Round a solid: walk the footpath, briskly.
            Some(w) => (w - self.body.position)
                .try_normalize(1e-9)
                .map_or(Vec2::zeros(), |u| u * (sv_seen.norm() + CATCH_UP_MPS).min(lim.forward_mps)),
            None => sv_seen + catch_up((target - self.body.position) / 0.5),
        };
        // They also walk with the bar's pull, felt a reflex latency late (beyond what
        // they mean to exert): a partner's pull is followed faster than it is seen.
        let intended = self.intended_force(pair, k);
        let pull = self.felt.front().copied().unwrap_or_else(Vec2::zeros) - intended;
        v_cmd -= pull / BODY_ADMITTANCE_NS_M;
        let d = map.distance_to_solid(&self.body.position);
        let keep = self.body.radius + 0.1;
        if d < keep
            && let Some(n) = away_from_solids(map, &self.body.position)
        {
            v_cmd += n * 3.0 * (keep - d);
        }
        let robot = (pair.pose.position(), pair.cfg.robot_radius_m);
        // They face where the pair goes, but turn to walk forwards when they must move
        // fast another way (round the robot, or when it spins).
        let face = if v_cmd.norm() > 0.5 { v_cmd.y.atan2(v_cmd.x) } else { pair.pose.yaw };
        self.brushing =
            self.body.step(v_cmd, face, &lim, dt, map, robot) || map.distance_to_solid(&self.body.position) < self.body.radius;
        // 5. The arm: the hand is held in space where they expect the bar's end — at
        // their slot on the robot as they see it moving, delay bridged — plus their
        // lead, within reach of the body: it follows that point's seen motion and
        // closes errors in POSTURE_S. The bar's end is where the robot's arm actually
        // holds it; the arm is a spring–damper between the two.
        let old = self.hand_anchor;
        // Force regulation: they feel the arm's elastic force (a reflex latency late) and
        // move the hand to bring it to what they mean to exert (K·lead), at a bandwidth
        // of FORCE_RATE: people keep the internal force of a carried object low.
        let felt_force = self.felt.front().copied().unwrap_or_else(Vec2::zeros);
        let comply = (felt_force - intended) * (FORCE_RATE / k);
        let v_hand = felt.hand_v + (hand_pred + self.lead - self.hand_anchor) / POSTURE_S - comply;
        self.hand_anchor += v_hand * dt;
        let off = self.hand_anchor - self.body.position;
        if off.norm() > REACH_M {
            self.hand_anchor = self.body.position + off * (REACH_M / off.norm());
        }
        let hand_rate = (self.hand_anchor - old) / dt;
        // The arm's stiffness is an ellipse: `K` along the arm (the bar), a third of it
        // across (Mussa-Ivaldi et al. 1985: anisotropy of two to four); damping alike.
        let along = pair.bar_direction();
        let across = Vec2::new(-along.y, along.x);
        let (dx, dv) = (self.hand_anchor - pair.hand(), hand_rate - pair.hand_velocity());
        let d = self.traits.arm_damping_ns_m;
        let elastic = along * (k * dx.dot(&along)) + across * (k * dx.dot(&across) / ARM_ANISOTROPY);
        let spring = elastic + along * (d * dv.dot(&along)) + across * (d * dv.dot(&across) / ARM_ANISOTROPY);
        // What they feel is at most what their arm can hold.
        self.felt.push_back(saturate(elastic, self.traits.strength_n));
        let latency = (HAPTIC_DELAY_S / dt).round() as usize;
        while self.felt.len() > latency + 1 {
            self.felt.pop_front();
        }
        // Tremor: first-order filtered Gaussian noise with σ = force_noise_n.
        let n = Normal::new(0.0, 1.0).ok();
        let mut g = || n.map_or(0.0, |n| n.sample(rng));
        let alpha = (dt / 0.2).min(1.0);
        let white = Vec2::new(g(), g()) * self.traits.force_noise_n * (2.0 / alpha).sqrt();
        self.noise_state += (white - self.noise_state) * alpha;
        let f = spring + self.noise_state;
        self.force = if f.x.is_finite() && f.y.is_finite() { saturate(f, self.traits.strength_n) } else { Vec2::zeros() };
    }
}
