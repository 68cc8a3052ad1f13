//! Generalized advantage estimation over a `(T, n_envs)` rollout, computed exactly as
//! stable-baselines3's `RolloutBuffer.compute_returns_and_advantage` does (float32
//! arithmetic in the same order).

use crate::error::{check_len, CoreError, CoreResult};

/// Checks that a discount-like parameter lies in [0, 1].
pub fn check_unit(name: &str, v: f64) -> CoreResult<()> {
    if !(0.0..=1.0).contains(&v) {
        return Err(CoreError::value(format!(
            "{name} must lie in [0, 1], got {v}"
        )));
    }
    Ok(())
}

/// Fills `advantages` and `returns` (each `(T, n_envs)` row-major).
///
/// `episode_starts[t, e]` is 1 where step `t` of env `e` began a new episode;
/// `last_values` / `last_dones` (`n_envs`) describe the state after the last step.
#[allow(clippy::too_many_arguments)]
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    episode_starts: &[f32],
    last_values: &[f32],
    last_dones: &[f32],
    n_steps: usize,
    n_envs: usize,
    gamma: f64,
    gae_lambda: f64,
    advantages: &mut [f32],
    returns: &mut [f32],
) -> CoreResult<()> {
    check_unit("gamma", gamma)?;
    check_unit("gae_lambda", gae_lambda)?;
    check_len("values", values.len(), n_steps, n_envs)?;
    check_len("rewards", rewards.len(), n_steps, n_envs)?;
    check_len("episode_starts", episode_starts.len(), n_steps, n_envs)?;
    check_len("last_values", last_values.len(), 1, n_envs)?;
    check_len("last_dones", last_dones.len(), 1, n_envs)?;
    check_len("advantages", advantages.len(), n_steps, n_envs)?;
    check_len("returns", returns.len(), n_steps, n_envs)?;
    if n_steps == 0 || n_envs == 0 {
        // nothing to compute (and no loop over millions of empty rows of a (n, 0) array)
        return Ok(());
    }
    let g = gamma as f32;
    let gl = (gamma * gae_lambda) as f32;
    let mut last = vec![0.0f32; n_envs];
    for step in (0..n_steps).rev() {
        let row = step * n_envs;
        // After the last step the bootstrap comes from `last_values`, cut where the episode
        // ended; inside the rollout from the next step, cut where a new episode began.
        let (next_values, next_cut): (&[f32], &[f32]) = if step + 1 == n_steps {
            (last_values, last_dones)
        } else {
            let nrow = row + n_envs;
            (
                &values[nrow..nrow + n_envs],
                &episode_starts[nrow..nrow + n_envs],
            )
        };
        for e in 0..n_envs {
            let nnt = 1.0 - next_cut[e];
            let delta = rewards[row + e] + g * next_values[e] * nnt - values[row + e];
            last[e] = delta + gl * nnt * last[e];
            advantages[row + e] = last[e];
            returns[row + e] = last[e] + values[row + e];
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_env_by_hand() {
        // T = 3, one env, no episode boundary, last state terminal.
        let r = [1.0, 1.0, 1.0];
        let v = [0.5, 0.5, 0.5];
        let starts = [1.0, 0.0, 0.0];
        let mut adv = [0.0; 3];
        let mut ret = [0.0; 3];
        gae(
            &r,
            &v,
            &starts,
            &[9.0],
            &[1.0],
            3,
            1,
            0.9,
            1.0,
            &mut adv,
            &mut ret,
        )
        .unwrap();
        // lambda = 1: returns are discounted sums of rewards
        let expect = [1.0 + 0.9 + 0.81, 1.0 + 0.9, 1.0];
        for i in 0..3 {
            assert!((ret[i] - expect[i]).abs() < 1e-6, "{ret:?}");
            assert!((adv[i] - (expect[i] - 0.5)).abs() < 1e-6);
        }
    }

    #[test]
    fn episode_start_cuts_bootstrap() {
        let r = [0.0, 0.0];
        let v = [0.0, 5.0];
        let mut adv = [0.0; 2];
        let mut ret = [0.0; 2];
        gae(
            &r,
            &v,
            &[0.0, 1.0],
            &[0.0],
            &[1.0],
            2,
            1,
            0.99,
            0.95,
            &mut adv,
            &mut ret,
        )
        .unwrap();
        assert_eq!(adv[0], 0.0);
    }

    #[test]
    fn rejects_bad_parameters() {
        let mut a = [0.0; 1];
        let mut b = [0.0; 1];
        let e = gae(
            &[0.0],
            &[0.0],
            &[0.0],
            &[0.0],
            &[0.0],
            1,
            1,
            1.5,
            0.9,
            &mut a,
            &mut b,
        );
        assert!(e.unwrap_err().to_string().contains("gamma"));
        let e = gae(
            &[0.0],
            &[0.0],
            &[0.0],
            &[0.0],
            &[0.0],
            1,
            1,
            0.9,
            -0.1,
            &mut a,
            &mut b,
        );
        assert!(e.unwrap_err().to_string().contains("gae_lambda"));
        let e = gae(
            &[0.0; 2],
            &[0.0],
            &[0.0],
            &[0.0],
            &[0.0],
            1,
            1,
            0.9,
            0.9,
            &mut a,
            &mut b,
        );
        assert!(e.unwrap_err().to_string().contains("rewards"));
    }
}
