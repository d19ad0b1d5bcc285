//! Tachometer pulse trains aligned to the model's shaft angles.
//!
//! A shaft with angle θ(t) (rad, fixed frame, sampled) and P pulses per revolution gives pulse k
//! a rising edge where θ P / 2π crosses the integer k and a falling edge where it crosses
//! k + duty (so a pulse spans the same shaft angle at any speed, like a slotted disc). Crossing
//! times are found to sub-sample precision by linear interpolation between samples, then each
//! edge is displaced by independent Gaussian timing jitter N(0, σ_j²), and the 0/1 train is
//! sampled: sample i (time i/f_s) is high when t_rise ≤ i/f_s < t_fall. Only upward crossings are
//! taken, one per level in order, so a vibrating (non-monotone) angle does not double-count.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Add a 0/`level` pulse train of `pulses_per_rev` pulses per revolution of `angle` (rad) to
/// `out`; returns the number of rising edges inside the record. `jitter_samples` is the edge
/// jitter standard deviation in samples; `duty` the high fraction of a pulse period, (0, 1).
pub fn add_pulse_train(
    angle: &[f64],
    pulses_per_rev: u32,
    duty: f64,
    jitter_samples: f64,
    level: f32,
    rng: &mut ChaCha8Rng,
    out: &mut [f32],
) -> usize {
    let n = angle.len().min(out.len());
    if n == 0 || pulses_per_rev == 0 {
        return 0;
    }
    let p = pulses_per_rev as f64 / std::f64::consts::TAU;
    let u = |i: usize| angle[i] * p;
    let jitter = |rng: &mut ChaCha8Rng| {
        if jitter_samples > 0.0 {
            jitter_samples * rng.sample::<f64, _>(StandardNormal)
        } else {
            0.0
        }
    };
    // Pulse in progress at the start (rising edge before the record).
    let u0 = u(0);
    let k0 = u0.floor();
    let mut rises = 0usize;
    let mut pending_rise: Option<f64> = None; // time (samples) of the current pulse's rising edge
    let mut next_level;
    let mut looking_for_fall;
    if u0 - k0 < duty {
        pending_rise = Some(f64::NEG_INFINITY);
        next_level = k0 + duty;
        looking_for_fall = true;
    } else {
        next_level = k0 + 1.0;
        looking_for_fall = false;
    }
    let fill = |out: &mut [f32], t_rise: f64, t_fall: f64| {
        let start = if t_rise <= 0.0 {
            0
        } else {
            t_rise.ceil() as usize
        };
        let stop = if t_fall <= 0.0 {
            0
        } else {
            (t_fall.ceil() as usize).min(n)
        };
        for v in out.iter_mut().take(stop).skip(start) {
            *v += level;
        }
    };
    let mut ua = u0;
    for i in 0..n - 1 {
        let ub = u(i + 1);
        // Several levels can be crossed in one interval at very high pulse rates.
        while ua < next_level && ub >= next_level {
            let t = i as f64 + (next_level - ua) / (ub - ua);
            if looking_for_fall {
                let rise = pending_rise.take().unwrap_or(f64::NEG_INFINITY);
                let mut fall = t + jitter(rng);
                if rise.is_finite() && fall <= rise {
                    fall = rise + 1.0;
                }
                fill(out, rise, fall);
                next_level = next_level - duty + 1.0;
                looking_for_fall = false;
            } else {
                let rise = (t + jitter(rng)).max(0.0);
                pending_rise = Some(rise);
                rises += 1;
                next_level += duty;
                looking_for_fall = true;
            }
        }
        ua = ua.max(ub);
    }
    if let Some(rise) = pending_rise {
        fill(out, rise, f64::INFINITY);
    }
    rises
}
