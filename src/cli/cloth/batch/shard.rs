//! Shards: the K-th of N deterministic parts of a manifest, from `--shard K/N` or from the
//! cluster scheduler's environment (a Slurm job array, a Kubernetes Indexed Job).

use std::fmt;

/// Part `k` (1-based) of `n`: the jobs whose manifest index `i` (0-based) has `i % n == k - 1`.
/// Dealt round robin, so that neighbouring jobs of a sweep (often of similar cost) spread over
/// the shards.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub k: u64,
    pub n: u64,
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// The Kubernetes variable that gives an Indexed Job's shard count (Kubernetes passes only the
/// index, `JOB_COMPLETION_INDEX`): set it to the Job's `completions`.
pub const SHARD_COUNT_VAR: &str = "GPGPU_SHARD_COUNT";

impl Shard {
    /// The whole manifest.
    pub const ALL: Shard = Shard { k: 1, n: 1 };

    /// Parses `K/N` with 1 <= K <= N.
    pub fn parse(s: &str) -> Result<Shard, String> {
        let bad = || format!("--shard {s:?}: expected K/N with 1 <= K <= N, as 3/8");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n) = (
            k.trim().parse::<u64>().map_err(|_| bad())?,
            n.trim().parse::<u64>().map_err(|_| bad())?,
        );
        if k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }

    /// Whether job `index` (0-based, in manifest order) is in this shard.
    pub fn has(&self, index: usize) -> bool {
        index as u64 % self.n == self.k - 1
    }

    /// The shard the environment names, and where it was read from: a Slurm array task
    /// (`SLURM_ARRAY_TASK_ID` counted from `SLURM_ARRAY_TASK_MIN` in steps of
    /// `SLURM_ARRAY_TASK_STEP`, of `SLURM_ARRAY_TASK_COUNT`), or a Kubernetes Indexed Job
    /// (`JOB_COMPLETION_INDEX`, of [`SHARD_COUNT_VAR`]). `None` when neither is set.
    pub fn from_env(
        get: impl Fn(&str) -> Option<String>,
    ) -> Result<Option<(Shard, &'static str)>, String> {
        let num = |k: &str| -> Result<Option<u64>, String> {
            match get(k) {
                None => Ok(None),
                Some(v) if v.trim().is_empty() => Ok(None),
                Some(v) => v
                    .trim()
                    .parse::<u64>()
                    .map(Some)
                    .map_err(|_| format!("{k}={v:?} is not a whole number")),
            }
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
            let count = num("SLURM_ARRAY_TASK_COUNT")?
                .ok_or("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not")?;
            if id < min || (id - min) % step != 0 || (id - min) / step >= count {
                return Err(format!(
                    "SLURM_ARRAY_TASK_ID={id} is not one of the {count} tasks from \
                     SLURM_ARRAY_TASK_MIN={min} in steps of {step}"
                ));
            }
            return Ok(Some((
                Shard {
                    k: (id - min) / step + 1,
                    n: count,
                },
                "Slurm job array",
            )));
        }
        if let Some(index) = num("JOB_COMPLETION_INDEX")? {
            let n = num(SHARD_COUNT_VAR)?.ok_or_else(|| {
                format!(
                    "JOB_COMPLETION_INDEX is set but {SHARD_COUNT_VAR} is not: set it to the \
                     Indexed Job's completions, or pass --shard K/N"
                )
            })?;
            if index >= n {
                return Err(format!(
                    "JOB_COMPLETION_INDEX={index} is past {SHARD_COUNT_VAR}={n} shards"
                ));
            }
            return Ok(Some((Shard { k: index + 1, n }, "Kubernetes Indexed Job")));
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| m.get(k).cloned()
    }

    #[test]
    fn shards_parse_and_partition_every_index_once() {
        assert_eq!(Shard::parse("3/8"), Ok(Shard { k: 3, n: 8 }));
        for bad in ["0/3", "4/3", "3", "a/b", "1/0", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        for i in 0..50 {
            let owners = (1..=7).filter(|&k| Shard { k, n: 7 }.has(i)).count();
            assert_eq!(owners, 1);
        }
    }

    #[test]
    fn slurm_and_kubernetes_name_the_shard() {
        let s = Shard::from_env(env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "10"),
        ]));
        assert_eq!(s, Ok(Some((Shard { k: 5, n: 10 }, "Slurm job array"))));
        let stepped = Shard::from_env(env(&[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "5"),
        ]));
        assert_eq!(stepped.unwrap().unwrap().0, Shard { k: 3, n: 5 });
        let k8s = Shard::from_env(env(&[
            ("JOB_COMPLETION_INDEX", "0"),
            (SHARD_COUNT_VAR, "4"),
        ]));
        assert_eq!(k8s.unwrap().unwrap().0, Shard { k: 1, n: 4 });
        assert!(Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "0")])).is_err());
        assert!(
            Shard::from_env(env(&[
                ("SLURM_ARRAY_TASK_ID", "11"),
                ("SLURM_ARRAY_TASK_COUNT", "10")
            ]))
            .is_err()
        );
        assert_eq!(Shard::from_env(env(&[])), Ok(None));
    }
}
