//! A recorded run's messages matched to the 10 Hz grid, and the gap policy's repair:
//! [`match_grid`], [`repair_gaps`]. The window builder matches each topic with them; the
//! predictor service applies the same policy to its live frames as they come.

/// For each of the `n` grid times `t0 + k·dt`, the index into `times` (sorted, ns) of
/// the message that counts for it: the newest at or before `g + skew`, if it is not
/// older than `g − skew` (`latched`: however old, as a latched topic's last message
/// holds until the next).
pub fn match_grid(times: &[u64], t0: u64, dt: u64, n: usize, skew: u64, latched: bool) -> Vec<Option<usize>> {
    let mut out = Vec::with_capacity(n);
    let mut next = 0usize; // first message after g + skew
    for k in 0..n {
        let g = t0.saturating_add((k as u64).saturating_mul(dt));
        while next < times.len() && times[next] <= g.saturating_add(skew) {
            next += 1;
        }
        let m = next.checked_sub(1).filter(|&i| latched || times[i].saturating_add(skew) >= g);
        out.push(m);
    }
    out
}

/// [`GapPolicy::Repair`](crate::GapPolicy::Repair): holds the last message through each
/// gap of at most `max` frames that follows a message (a gap at the start, or a longer
/// one, stays a gap); returns which frames were filled.
pub fn repair_gaps(matches: &mut [Option<usize>], max: usize) -> Vec<bool> {
    let mut filled = vec![false; matches.len()];
    let mut k = 0;
    while k < matches.len() {
        if matches[k].is_some() {
            k += 1;
            continue;
        }
        let start = k;
        while k < matches.len() && matches[k].is_none() {
            k += 1;
        }
        if start > 0 && k - start <= max {
            let held = matches[start - 1];
            for i in start..k {
                matches[i] = held;
                filled[i] = true;
            }
        }
    }
    filled
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_matching_with_skew_and_latch() {
        // Messages at 0, 100, 300 ms (200 dropped), 390 ms; grid every 100 ms, skew 50.
        let t = [0, 100, 300, 390];
        let m = match_grid(&t, 0, 100, 5, 50, false);
        assert_eq!(m, [Some(0), Some(1), None, Some(2), Some(3)]);
        let m = match_grid(&[0], 0, 100, 3, 50, true);
        assert_eq!(m, [Some(0), Some(0), Some(0)]);
        // A message 60 ms late counts for neither neighbour.
        assert_eq!(match_grid(&[0, 160], 0, 100, 2, 50, false), [Some(0), None]);
        // Times near the end of u64 saturate rather than wrap.
        assert_eq!(match_grid(&[u64::MAX - 10], u64::MAX - 20, 100, 2, 50, false), [Some(0), Some(0)]);
    }

    #[test]
    fn repair_holds_short_gaps_after_a_message() {
        let mut m = vec![None, Some(0), None, None, Some(1), None, None, None, Some(2)];
        let filled = repair_gaps(&mut m, 2);
        assert_eq!(m, [None, Some(0), Some(0), Some(0), Some(1), None, None, None, Some(2)]);
        assert_eq!(filled.iter().filter(|f| **f).count(), 2);
        // A gap at the end is held like one in the middle.
        let mut m = vec![Some(4), None];
        assert_eq!(repair_gaps(&mut m, 1), [false, true]);
        assert_eq!(m, [Some(4), Some(4)]);
    }
}
