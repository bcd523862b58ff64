//! `tprf render --shard K/N`: which part of a render this process computes. The eye's pixels
//! are cut into N contiguous runs and shard K (0-based) renders run K; inside a Slurm array job
//! the shard comes from `SLURM_ARRAY_TASK_ID` (less `SLURM_ARRAY_TASK_MIN`) and
//! `SLURM_ARRAY_TASK_COUNT` when `--shard` is not given. Each pixel's estimate depends only on
//! its own samples and their order, so `tprf merge` of the shards is the same bits as one run.

use anyhow::{Result, anyhow, bail};

/// Shard `index` of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The pixels `first..end` this shard renders of `pixels`.
    pub fn pixels(self, pixels: usize) -> (usize, usize) {
        let at = |k: usize| (k as u128 * pixels as u128 / self.count as u128) as usize;
        (at(self.index), at(self.index + 1))
    }
}

/// `K/N` with 0 <= K < N.
pub(super) fn parse(text: &str) -> Result<Shard> {
    let (k, n) = text
        .split_once('/')
        .ok_or_else(|| anyhow!("--shard {text}: expected K/N, e.g. 0/4 (shards count from 0)"))?;
    let number = |s: &str, what: &str| -> Result<usize> {
        s.trim()
            .parse::<usize>()
            .map_err(|_| anyhow!("--shard {text}: {what} `{s}` is not a whole number"))
    };
    let (index, count) = (number(k, "K")?, number(n, "N")?);
    if count == 0 || index >= count {
        bail!("--shard {text}: K must be at least 0 and below N (shards count from 0)");
    }
    Ok(Shard { index, count })
}

/// The shard `--shard` gives, else the one a Slurm array task's environment gives, else none.
pub(super) fn from_args_or_slurm(arg: Option<&str>) -> Result<Option<Shard>> {
    if let Some(text) = arg {
        return parse(text).map(Some);
    }
    let var = |name: &str| std::env::var(name).ok();
    let (Some(id), Some(count)) = (var("SLURM_ARRAY_TASK_ID"), var("SLURM_ARRAY_TASK_COUNT"))
    else {
        return Ok(None);
    };
    let min = var("SLURM_ARRAY_TASK_MIN").unwrap_or_else(|| "0".into());
    let parse_env = |name: &str, v: &str| -> Result<usize> {
        v.trim()
            .parse()
            .map_err(|_| anyhow!("{name}={v}: not a whole number"))
    };
    let (id, min, count) = (
        parse_env("SLURM_ARRAY_TASK_ID", &id)?,
        parse_env("SLURM_ARRAY_TASK_MIN", &min)?,
        parse_env("SLURM_ARRAY_TASK_COUNT", &count)?,
    );
    let index = id
        .checked_sub(min)
        .ok_or_else(|| anyhow!("SLURM_ARRAY_TASK_ID={id} is below SLURM_ARRAY_TASK_MIN={min}"))?;
    parse(&format!("{index}/{count}"))
        .map(Some)
        .map_err(|e| anyhow!("from Slurm's array variables: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_every_pixel_once_and_bad_text_is_refused() {
        for (pixels, count) in [(1, 4), (9, 4), (100, 7), (65_536, 3)] {
            let mut next = 0;
            for index in 0..count {
                let (a, b) = Shard { index, count }.pixels(pixels);
                assert_eq!(a, next);
                assert!(b >= a);
                next = b;
            }
            assert_eq!(next, pixels);
        }
        assert_eq!(parse("2/5").unwrap(), Shard { index: 2, count: 5 });
        for bad in ["5/5", "1/0", "x/3", "3", "-1/2"] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }
}
