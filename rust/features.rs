//! One-pass construction of network inputs for batches that may mix tasks of different
//! sizes: each row's state is (optionally) normalized over its task's own dimensions and
//! zero-padded to the largest state size; its action is copied (continuous) or one-hot
//! encoded (discrete) and zero-padded to the largest action width; state ⊕ action is written
//! into one caller-provided float32 array.

use crate::error::{CoreError, CoreResult};
use crate::limits::check_dim;

/// The sizes of one task.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaskShape {
    /// Number of state dimensions.
    pub obs_dim: usize,
    /// Number of action dimensions (continuous) or of actions (discrete).
    pub act_dim: usize,
    /// Whether actions are indices into `act_dim` choices.
    pub discrete: bool,
}

/// The shared input layout of a set of tasks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    tasks: Vec<TaskShape>,
    max_obs: usize,
    max_act: usize,
    include_action: bool,
}

/// Which task each row of a batch belongs to.
#[derive(Debug, Clone, Copy)]
pub enum TaskIds<'a> {
    /// Every row belongs to this task.
    One(i64),
    /// Row i belongs to task `ids[i]`.
    PerRow(&'a [i64]),
}

impl Layout {
    pub fn new(tasks: Vec<TaskShape>, include_action: bool) -> CoreResult<Self> {
        if tasks.is_empty() {
            return Err(CoreError::value("layout needs at least one task"));
        }
        for (k, t) in tasks.iter().enumerate() {
            if t.obs_dim == 0 || t.act_dim == 0 {
                return Err(CoreError::value(format!(
                    "task {k} has obs_dim {} and act_dim {}; both must be positive",
                    t.obs_dim, t.act_dim
                )));
            }
            // bounded dims keep `width()` (a sum of two) from overflowing
            check_dim(&format!("tasks[{k}].obs_dim"), t.obs_dim)?;
            check_dim(&format!("tasks[{k}].act_dim"), t.act_dim)?;
        }
        let max_obs = tasks.iter().map(|t| t.obs_dim).max().unwrap_or(0);
        let max_act = tasks.iter().map(|t| t.act_dim).max().unwrap_or(0);
        Ok(Layout {
            tasks,
            max_obs,
            max_act,
            include_action,
        })
    }

    pub fn tasks(&self) -> &[TaskShape] {
        &self.tasks
    }
    pub fn max_obs(&self) -> usize {
        self.max_obs
    }
    pub fn max_act(&self) -> usize {
        self.max_act
    }
    pub fn include_action(&self) -> bool {
        self.include_action
    }
    /// Width of one output row.
    pub fn width(&self) -> usize {
        self.max_obs + if self.include_action { self.max_act } else { 0 }
    }

    fn task(&self, id: i64) -> CoreResult<&TaskShape> {
        usize::try_from(id)
            .ok()
            .and_then(|k| self.tasks.get(k))
            .ok_or_else(|| {
                CoreError::value(format!(
                    "unknown task id {id}: the layout has tasks 0..{}",
                    self.tasks.len()
                ))
            })
    }
}

/// Normalization statistics over the padded state width: `mean` and `inv_std`.
pub struct Normalizer<'a> {
    pub mean: &'a [f32],
    pub inv_std: &'a [f32],
    pub clip: f32,
}

/// Builds `rows` input rows into `out` (`rows × layout.width()`).
///
/// `obs` has `obs_cols` columns (at least each row's task `obs_dim`; extra columns are
/// ignored). `act` has `act_cols` columns: continuous rows use the first `act_dim` of them,
/// discrete rows read the action index from column 0.
#[allow(clippy::too_many_arguments)]
pub fn build_inputs(
    layout: &Layout,
    obs: &[f32],
    obs_cols: usize,
    act: Option<(&[f32], usize)>,
    task: TaskIds<'_>,
    norm: Option<&Normalizer<'_>>,
    rows: usize,
    out: &mut [f32],
) -> CoreResult<()> {
    let width = layout.width();
    if obs.len() != rows * obs_cols {
        return Err(CoreError::value(format!(
            "obs must have shape ({rows}, {obs_cols}), got {} values",
            obs.len()
        )));
    }
    if out.len() != rows * width {
        return Err(CoreError::value(format!(
            "out must have shape ({rows}, {width}), got {} values",
            out.len()
        )));
    }
    if let Some(n) = norm {
        if n.mean.len() != layout.max_obs || n.inv_std.len() != layout.max_obs {
            return Err(CoreError::value(format!(
                "obs_rms must have shape ({},), the padded state size, got ({},)",
                layout.max_obs,
                n.mean.len()
            )));
        }
    }
    if layout.include_action {
        match act {
            None => {
                return Err(CoreError::value(
                    "act is required: the layout includes actions",
                ))
            }
            Some((a, cols)) if a.len() != rows * cols => {
                return Err(CoreError::value(format!(
                    "act must have shape ({rows}, {cols}), got {} values",
                    a.len()
                )))
            }
            _ => {}
        }
    }
    if let TaskIds::PerRow(ids) = task {
        if ids.len() != rows {
            return Err(CoreError::value(format!(
                "task must hold one id per row ({rows}), got {}",
                ids.len()
            )));
        }
    }
    let single = match task {
        TaskIds::One(id) => Some(*layout.task(id)?),
        TaskIds::PerRow(_) => None,
    };
    for i in 0..rows {
        let shape = match (single, task) {
            (Some(s), _) => s,
            (None, TaskIds::PerRow(ids)) => *layout.task(ids[i])?,
            (None, TaskIds::One(id)) => *layout.task(id)?,
        };
        if shape.obs_dim > obs_cols {
            return Err(CoreError::value(format!(
                "obs has {obs_cols} columns but row {i}'s task has {} state dimensions",
                shape.obs_dim
            )));
        }
        let src = &obs[i * obs_cols..i * obs_cols + shape.obs_dim];
        let dst = &mut out[i * width..(i + 1) * width];
        let (state, action) = dst.split_at_mut(layout.max_obs);
        match norm {
            Some(n) => {
                for j in 0..shape.obs_dim {
                    state[j] = ((src[j] - n.mean[j]) * n.inv_std[j]).clamp(-n.clip, n.clip);
                }
            }
            None => state[..shape.obs_dim].copy_from_slice(src),
        }
        state[shape.obs_dim..].fill(0.0);
        if !layout.include_action {
            continue;
        }
        let (a, cols) = act.unwrap_or((&[], 0));
        action.fill(0.0);
        if shape.discrete {
            if cols == 0 {
                return Err(CoreError::value("act must have at least one column"));
            }
            let v = a[i * cols];
            let k = v as i64;
            if !(v.fract() == 0.0 && k >= 0 && (k as usize) < shape.act_dim) {
                return Err(CoreError::value(format!(
                    "act row {i} holds {v}, not an action index in 0..{}",
                    shape.act_dim
                )));
            }
            action[k as usize] = 1.0;
        } else {
            if shape.act_dim > cols {
                return Err(CoreError::value(format!(
                    "act has {cols} columns but row {i}'s task has {} action dimensions",
                    shape.act_dim
                )));
            }
            action[..shape.act_dim].copy_from_slice(&a[i * cols..i * cols + shape.act_dim]);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pads_and_one_hot_encodes() {
        let layout = Layout::new(
            vec![
                TaskShape {
                    obs_dim: 3,
                    act_dim: 1,
                    discrete: false,
                },
                TaskShape {
                    obs_dim: 4,
                    act_dim: 2,
                    discrete: true,
                },
            ],
            true,
        )
        .unwrap();
        assert_eq!(layout.width(), 6);
        let obs = [1.0, 2.0, 3.0, 9.0, 5.0, 6.0, 7.0, 8.0];
        let act = [0.5, 1.0];
        let mut out = [7.0f32; 12];
        build_inputs(
            &layout,
            &obs,
            4,
            Some((&act, 1)),
            TaskIds::PerRow(&[0, 1]),
            None,
            2,
            &mut out,
        )
        .unwrap();
        assert_eq!(
            out,
            [1.0, 2.0, 3.0, 0.0, 0.5, 0.0, 5.0, 6.0, 7.0, 8.0, 0.0, 1.0]
        );
        let bad = build_inputs(
            &layout,
            &obs,
            4,
            Some((&[0.0, 2.0], 1)),
            TaskIds::PerRow(&[0, 1]),
            None,
            2,
            &mut out,
        );
        assert!(bad.unwrap_err().to_string().contains("action index"));
        let bad = build_inputs(
            &layout,
            &obs,
            4,
            Some((&act, 1)),
            TaskIds::One(5),
            None,
            2,
            &mut out,
        );
        assert!(bad.unwrap_err().to_string().contains("unknown task id 5"));
    }

    #[test]
    fn normalizes_native_dimensions_only() {
        let layout = Layout::new(
            vec![
                TaskShape {
                    obs_dim: 1,
                    act_dim: 1,
                    discrete: false,
                },
                TaskShape {
                    obs_dim: 2,
                    act_dim: 1,
                    discrete: false,
                },
            ],
            false,
        )
        .unwrap();
        let n = Normalizer {
            mean: &[1.0, 1.0],
            inv_std: &[0.5, 0.5],
            clip: f32::INFINITY,
        };
        let mut out = [9.0f32; 2];
        build_inputs(
            &layout,
            &[3.0],
            1,
            None,
            TaskIds::One(0),
            Some(&n),
            1,
            &mut out,
        )
        .unwrap();
        assert_eq!(out, [1.0, 0.0]);
    }
}
