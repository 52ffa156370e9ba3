//! The coupled loop of the pair, linearised along the walking direction: its stability
//! over the simulated cohort's ranges of arm stiffness, damping, reaction delay and
//! force gain, for the paper's controller and for pia's (docs/partnership.md).
//!
//! `cargo run --release -p pia-sim --example loop_stability [-- out.json]`
//!
//! The model is the simulator's, without its limits and saturations:
//! - the base follows its command with the wheel controller's lag (`PairConfig::tau_s`);
//! - the wrist sensor publishes the mean of its 100 Hz samples over each 0.1 s tick;
//! - the controller runs eq. 14–15 and the PD of eq. 20 at 10 Hz on the human's share,
//!   neutral (`1 + i_im = 1`) or collaborating (`1 + i_im = 2`); pia's adds its force
//!   filter and its admittance lag (`[partnership]`);
//! - the person (`crates/lab/sim/src/human.rs`) leads the object by `g·(v_des − v_seen)/K`, with
//!   `v_seen` the robot's speed a reaction delay late, changed smoothly (`INTENT_S`); their
//!   hand follows the bar's end as they feel it (a reflex latency late), closes its
//!   posture error in `POSTURE_S`, and regulates the felt elastic force to the one they
//!   mean at `FORCE_RATE`; the arm is a spring–damper (`K`, `D`) from the hand to the
//!   bar's end.
//!
//! One 0.1 s period of this multi-rate linear system is a matrix `M` (built column by
//! column from unit states); the pair is stable when every eigenvalue of `M` lies inside
//! the unit circle, but for the one at 1 exactly (the pair walking on together, robot
//! and hand moved alike, is an equilibrium). The spectral radius `ρ` gives the slowest mode's decay per tick and
//! its angle the oscillation's frequency.
#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::VecDeque;

use nalgebra::DMatrix;
use pia_forcemodel::Params;
use pia_sim::{FORCE_RATE, HAPTIC_DELAY_S, INTENT_S, POSTURE_S, PairConfig, TraitRanges};

const H: f64 = 0.01;
const SUB: usize = 10;
const T: f64 = H * SUB as f64;

#[derive(Clone, Copy)]
struct Person {
    k: f64,
    d: f64,
    delay_s: f64,
    gain: f64,
}

#[derive(Clone, Copy)]
struct Ctrl {
    /// `(1 + i_im)`.
    amplification: f64,
    filter_s: f64,
    admittance_s: f64,
}

/// The state of the linearised pair (deviations from a steady walk).
#[derive(Clone)]
struct State {
    x_r: f64,
    v_r: f64,
    cmd: f64,
    x_h: f64,
    v_h: f64,
    lead: f64,
    filt: f64,
    f_prev: f64,
    f_acc: f64,
    /// The robot's speed over the reaction delay (front: the oldest).
    seen_v: VecDeque<f64>,
    /// The bar's end position and speed, and the arm's elastic force, over the reflex latency.
    felt_x: VecDeque<f64>,
    felt_v: VecDeque<f64>,
    felt_f: VecDeque<f64>,
}

impl State {
    fn zero(p: &Person) -> Self {
        let nd = (p.delay_s / H).round() as usize + 1;
        let nf = (HAPTIC_DELAY_S / H).round() as usize + 1;
        State {
            x_r: 0.0,
            v_r: 0.0,
            cmd: 0.0,
            x_h: 0.0,
            v_h: 0.0,
            lead: 0.0,
            filt: 0.0,
            f_prev: 0.0,
            f_acc: 0.0,
            seen_v: vec![0.0; nd].into(),
            felt_x: vec![0.0; nf].into(),
            felt_v: vec![0.0; nf].into(),
            felt_f: vec![0.0; nf].into(),
        }
    }

    fn to_vec(&self) -> Vec<f64> {
        let mut v = vec![self.x_r, self.v_r, self.cmd, self.x_h, self.v_h, self.lead, self.filt, self.f_prev, self.f_acc];
        for q in [&self.seen_v, &self.felt_x, &self.felt_v, &self.felt_f] {
            v.extend(q.iter());
        }
        v
    }

    fn from_vec(p: &Person, v: &[f64]) -> Self {
        let mut s = State::zero(p);
        [s.x_r, s.v_r, s.cmd, s.x_h, s.v_h, s.lead, s.filt, s.f_prev, s.f_acc] =
            [v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]];
        let mut i = 9;
        for q in [&mut s.seen_v, &mut s.felt_x, &mut s.felt_v, &mut s.felt_f] {
            for x in q.iter_mut() {
                *x = v[i];
                i += 1;
            }
        }
        s
    }
}

fn push(q: &mut VecDeque<f64>, x: f64) {
    q.pop_front();
    q.push_back(x);
}

/// One 0.1 s period: the controller's tick, then ten physics steps.
fn period(s: &mut State, p: &Person, c: &Ctrl, params: &Params, tau_b: f64) {
    let pp = &params.controller;
    let (w_e, w_h, f_max) = (params.situation.w_e, params.situation.w_h, params.environment.f_max_n);
    // The sensor's mean over the last period.
    let measured = s.f_acc / SUB as f64;
    s.f_acc = 0.0;
    let read = if c.filter_s > 0.0 { s.filt + (measured - s.filt) * (1.0 - (-T / c.filter_s).exp()) } else { measured };
    s.filt = read;
    let f_hat = c.amplification * w_h / (w_e + w_h) * read / f_max;
    // e = −F̂; u = k_P·e + k_D·ė.
    let u = pp.kp * -f_hat + pp.kd * (-(f_hat - s.f_prev) / T);
    s.f_prev = f_hat;
    let target = pp.linear_gain * u;
    s.cmd = if c.admittance_s > 0.0 { s.cmd + (target - s.cmd) * (1.0 - (-T / c.admittance_s).exp()) } else { target };
    for _ in 0..SUB {
        // The person.
        let v_seen = *s.seen_v.front().unwrap();
        let (xf, vf, ff) = (*s.felt_x.front().unwrap(), *s.felt_v.front().unwrap(), *s.felt_f.front().unwrap());
        let lead_now = p.gain * (0.0 - v_seen) / p.k;
        s.lead += (lead_now - s.lead) * (H / INTENT_S).min(1.0);
        let intended = p.k * s.lead;
        let hand_pred = xf + vf * HAPTIC_DELAY_S;
        s.v_h = vf + (hand_pred + s.lead - s.x_h) / POSTURE_S - (ff - intended) * (FORCE_RATE / p.k);
        s.x_h += s.v_h * H;
        // The robot.
        s.v_r += (s.cmd - s.v_r) * (H / tau_b).min(1.0);
        s.x_r += s.v_r * H;
        let elastic = p.k * (s.x_h - s.x_r);
        let force = elastic + p.d * (s.v_h - s.v_r);
        s.f_acc += force;
        push(&mut s.seen_v, s.v_r);
        push(&mut s.felt_x, s.x_r);
        push(&mut s.felt_v, s.v_r);
        push(&mut s.felt_f, elastic);
    }
}

/// Spectral radius per 0.1 s and the dominant mode's frequency [Hz].
fn analyse(p: &Person, c: &Ctrl, params: &Params, tau_b: f64) -> (f64, f64) {
    let n = State::zero(p).to_vec().len();
    let mut m = DMatrix::<f64>::zeros(n, n);
    for j in 0..n {
        let mut e = vec![0.0; n];
        e[j] = 1.0;
        let mut s = State::from_vec(p, &e);
        period(&mut s, p, c, params, tau_b);
        for (i, x) in s.to_vec().into_iter().enumerate() {
            m[(i, j)] = x;
        }
    }
    let eig = m.complex_eigenvalues();
    // Walking on together (robot and hand moved alike) is an equilibrium: its eigenvalue
    // is 1 exactly, and it is not a mode of the loop.
    let dom = eig
        .iter()
        .filter(|l| (*l - nalgebra::Complex::new(1.0, 0.0)).norm() > 1e-6)
        .max_by(|a, b| a.norm().total_cmp(&b.norm()))
        .unwrap();
    (dom.norm(), dom.arg().abs() / (2.0 * std::f64::consts::PI * T))
}

fn main() {
    let out = std::env::args().nth(1);
    let r = TraitRanges::default();
    let tau_b = PairConfig::default().tau_s;
    let mid = |a: [f64; 2]| (a[0] + a[1]) / 2.0;
    let grid = |a: [f64; 2]| [a[0], mid(a), a[1]];
    let paper = Params::paper_strict();
    let mut pia = Params::default();
    // PIA_FILTER_S / PIA_ADMITTANCE_S / PIA_LINEAR_GAIN: try other values of pia's choices.
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(v) = env("PIA_FILTER_S") {
        pia.partnership.force_filter_s = v;
    }
    if let Some(v) = env("PIA_ADMITTANCE_S") {
        pia.partnership.linear_admittance_s = v;
    }
    let q = &pia.partnership;
    let mut rows = Vec::new();
    println!(
        "| controller | 1 + i_im | stable cases | ρ per tick (worst) | worst case (K, D, delay, gain) | its frequency [Hz] |"
    );
    println!("|---|---|---|---|---|---|");
    for (name, params, filter_s, admittance_s) in
        [("paper", &paper, 0.0, 0.0), ("pia", &pia, q.force_filter_s, q.linear_admittance_s)]
    {
        for amplification in [1.0, 2.0] {
            let c = Ctrl { amplification, filter_s, admittance_s };
            let (mut stable, mut total, mut worst) = (0, 0, (0.0f64, 0.0, [0.0; 4]));
            for k in grid(r.arm_stiffness_n_m) {
                for d in grid(r.arm_damping_ns_m) {
                    for delay_s in grid(r.reaction_delay_s) {
                        for gain in [r.force_gain[0], r.force_gain[1]] {
                            let p = Person { k, d, delay_s, gain };
                            let (rho, f) = analyse(&p, &c, params, tau_b);
                            total += 1;
                            stable += usize::from(rho < 1.0);
                            if rho > worst.0 {
                                worst = (rho, f, [k, d, delay_s, gain]);
                            }
                            rows.push(serde_json::json!({
                                "controller": name, "amplification": amplification, "arm_stiffness_n_m": k,
                                "arm_damping_ns_m": d, "reaction_delay_s": delay_s, "force_gain": gain,
                                "spectral_radius_per_tick": rho, "frequency_hz": f,
                            }));
                        }
                    }
                }
            }
            let w = worst.2;
            println!(
                "| {name} | {amplification} | {stable}/{total} | {:.3} | ({:.0} N/m, {:.1} N·s/m, {:.2} s, {:.0}) | {:.2} |",
                worst.0, w[0], w[1], w[2], w[3], worst.1
            );
        }
    }
    if let Some(path) = out {
        let doc = serde_json::json!({
            "command": std::env::args().collect::<Vec<_>>().join(" "),
            "model": "crates/lab/sim/examples/loop_stability.rs: the pair linearised along the walking direction",
            "cases": rows,
        });
        std::fs::write(path, serde_json::to_string_pretty(&doc).unwrap()).unwrap();
    }
}
