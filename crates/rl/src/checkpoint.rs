//! Policy files: a directory holding
//!
//! * `policy.safetensors`: the actor-critic's weights, `f32`, SB3 `state_dict` names and
//!   `[out, in]` weight layout (see [`crate::policy`]);
//! * `optimizer.safetensors` (trainer checkpoints only): Adam's first and second moments,
//!   named `exp_avg.<param>` and `exp_avg_sq.<param>`, so `--resume` continues with them;
//! * `manifest.json`: [`Manifest`]: format and crate version, network layout,
//!   hyperparameters, observation-normalisation statistics, steps done, seed, RNG positions,
//!   the size and FNV-1a-64 checksum of each tensor file, and caller metadata.
//!
//! Files are written to a temporary name and renamed, the manifest last, so an interrupted
//! save never leaves a file that loads as something else: a stale manifest's checksum does not
//! match new weights. Loading checks, and reports by file name: a missing file, a manifest
//! that is not valid JSON or not of this format, a tensor file whose size or checksum differs
//! from the manifest's (truncated or corrupted), a tensor that is missing or has the wrong
//! dtype or shape, and an observation size other than the caller expects.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::{Device, Tensor};
use safetensors::{Dtype, SafeTensors, tensor::TensorView};
use serde::{Deserialize, Serialize};

use crate::config::PpoConfig;
use crate::error::{Result, RlError};
use crate::normalize::{ObsNormalizer, RunningMeanStd};
use crate::ops::TanhImpl;
use crate::optim::Adam;
use crate::policy::{ActorCritic, NetLayout, Policy, PolicyNet};
use crate::ppo::{Ppo, RngState, rng_from_state, rng_state};

/// File name of the weights.
pub const WEIGHTS_FILE: &str = "policy.safetensors";
/// File name of the Adam moments.
pub const OPTIMIZER_FILE: &str = "optimizer.safetensors";
/// File name of the manifest.
pub const MANIFEST_FILE: &str = "manifest.json";
/// The manifest's `format` value.
pub const FORMAT: &str = "greentime-rl/ppo-policy";
/// The manifest format version this crate writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// A tensor file's size and checksum.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileDigest {
    /// File name, relative to the checkpoint directory.
    pub file: String,
    /// Size in bytes.
    pub bytes: u64,
    /// FNV-1a 64-bit hash of the contents, hex.
    pub fnv1a64: String,
}

/// The optimizer part of a trainer checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptimizerEntry {
    /// The moments file.
    pub file: FileDigest,
    /// Adam steps taken.
    pub step: u64,
}

/// The trainer's RNG positions.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RngStates {
    /// Action sampling.
    pub sample: RngState,
    /// Minibatch shuffling.
    pub shuffle: RngState,
}

/// The JSON manifest of a policy directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`FORMAT_VERSION`] when written.
    pub format_version: u32,
    /// This crate's version when written.
    pub crate_version: String,
    /// Network shape.
    pub layout: NetLayout,
    /// How the hidden layers compute tanh.
    pub tanh_impl: TanhImpl,
    /// Hyperparameters (absent for a bare [`Policy::save`]).
    pub config: Option<PpoConfig>,
    /// Env steps done.
    pub num_timesteps: u64,
    /// Rollouts done.
    pub n_rollouts: u64,
    /// Gradient epochs done.
    pub n_updates: u64,
    /// The training seed.
    pub seed: u64,
    /// Observation normalisation (frozen at evaluation), if used.
    pub obs_norm: Option<ObsNormalizer>,
    /// Return statistics of reward normalisation, if used (training only).
    pub reward_norm: Option<RunningMeanStd>,
    /// The weights file.
    pub weights: FileDigest,
    /// The optimizer moments (trainer checkpoints).
    pub optimizer: Option<OptimizerEntry>,
    /// RNG positions (trainer checkpoints).
    pub rng: Option<RngStates>,
    /// Whatever the caller stored (scenario, reward form, git revision...).
    pub metadata: serde_json::Value,
}

/// FNV-1a, 64 bits.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn io_err(path: &Path, source: std::io::Error) -> RlError {
    RlError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, bytes).map_err(|e| io_err(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| io_err(path, e))
}

fn read_file(path: &Path, what: &'static str) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => RlError::Missing {
            path: path.to_path_buf(),
            what,
        },
        _ => io_err(path, e),
    })
}

/// Serialises `(name, tensor)` pairs (`f32`) into a safetensors file in `dir`.
fn write_tensors(dir: &Path, file: &str, tensors: &[(String, Tensor)]) -> Result<FileDigest> {
    let mut data: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::with_capacity(tensors.len());
    for (name, t) in tensors {
        let values: Vec<f32> = t.flatten_all()?.to_vec1()?;
        let bytes = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        data.push((name.clone(), t.dims().to_vec(), bytes));
    }
    let views = data
        .iter()
        .map(|(n, s, b)| {
            TensorView::new(Dtype::F32, s.clone(), b)
                .map(|v| (n.clone(), v))
                .map_err(|e| RlError::Config(format!("tensor {n}: {e}")))
        })
        .collect::<Result<Vec<_>>>()?;
    let meta = HashMap::from([("format".to_string(), "pt".to_string())]);
    let bytes = safetensors::serialize(views, Some(meta))
        .map_err(|e| RlError::Config(format!("cannot serialise {file}: {e}")))?;
    let path = dir.join(file);
    write_atomic(&path, &bytes)?;
    Ok(FileDigest {
        file: file.to_string(),
        bytes: bytes.len() as u64,
        fnv1a64: format!("{:016x}", fnv1a64(&bytes)),
    })
}

/// Reads the tensors `expected` (name, shape) from the file `digest` names in `dir`,
/// checking size, checksum, presence, dtype and shape.
fn read_tensors(
    dir: &Path,
    digest: &FileDigest,
    expected: &[(String, Vec<usize>)],
    what: &'static str,
) -> Result<Vec<Tensor>> {
    let path = dir.join(&digest.file);
    let bytes = read_file(&path, what)?;
    let bad = |reason: String| RlError::Weights {
        path: path.clone(),
        reason,
    };
    if bytes.len() as u64 != digest.bytes {
        return Err(bad(format!(
            "it has {} bytes but the manifest recorded {} (truncated or overwritten)",
            bytes.len(),
            digest.bytes
        )));
    }
    let hash = format!("{:016x}", fnv1a64(&bytes));
    if hash != digest.fnv1a64 {
        return Err(bad(format!(
            "checksum {hash} differs from the manifest's {} (the file is corrupted or \
             belongs to another checkpoint)",
            digest.fnv1a64
        )));
    }
    let st = SafeTensors::deserialize(&bytes).map_err(|e| bad(format!("not safetensors: {e}")))?;
    let mut out = Vec::with_capacity(expected.len());
    for (name, shape) in expected {
        let view = st
            .tensor(name)
            .map_err(|_| bad(format!("tensor `{name}` is missing")))?;
        if view.dtype() != Dtype::F32 {
            return Err(bad(format!(
                "tensor `{name}` is {:?}, expected F32",
                view.dtype()
            )));
        }
        if view.shape() != shape.as_slice() {
            return Err(bad(format!(
                "tensor `{name}` has shape {:?}, expected {shape:?}",
                view.shape()
            )));
        }
        let values: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        // a NaN weight makes every action NaN, which would then be taken for the middle one
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!(
                "tensor `{name}` holds {} at element {i}; expected finite weights (the training diverged, or the file was altered)",
                values[i]
            )));
        }
        out.push(Tensor::from_vec(values, shape.as_slice(), &Device::Cpu)?);
    }
    Ok(out)
}

/// The checkpoint directory under `parent` with the most steps, among those written by
/// [`crate::CheckpointEvery`] (`step-<digits>`) that have a manifest; `None` if there is none.
pub fn latest_checkpoint(parent: impl AsRef<Path>) -> Option<PathBuf> {
    std::fs::read_dir(parent.as_ref())
        .ok()?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let steps: u64 = name.strip_prefix("step-")?.parse().ok()?;
            e.path()
                .join(MANIFEST_FILE)
                .is_file()
                .then(|| (steps, e.path()))
        })
        .max_by_key(|(steps, _)| *steps)
        .map(|(_, p)| p)
}

/// Reads and checks `dir/manifest.json`.
pub fn read_manifest(dir: impl AsRef<Path>) -> Result<Manifest> {
    let path = dir.as_ref().join(MANIFEST_FILE);
    let bytes = read_file(&path, "checkpoint manifest")?;
    let bad = |reason: String| RlError::Manifest {
        path: path.clone(),
        reason,
    };
    let m: Manifest = serde_json::from_slice(&bytes).map_err(|e| bad(e.to_string()))?;
    if m.format != FORMAT {
        return Err(bad(format!(
            "format is {:?}, expected {FORMAT:?}",
            m.format
        )));
    }
    if m.format_version != FORMAT_VERSION {
        return Err(bad(format!(
            "format version {} is not supported (this build reads {FORMAT_VERSION})",
            m.format_version
        )));
    }
    if m.layout.obs_dim == 0 || m.layout.act_dim == 0 {
        return Err(bad("layout has a zero observation or action size".into()));
    }
    if let Some(n) = m
        .obs_norm
        .as_ref()
        .filter(|n| n.rms.dim() != m.layout.obs_dim || n.rms.var.len() != m.layout.obs_dim)
    {
        return Err(bad(format!(
            "observation statistics have size {}, the network takes {}",
            n.rms.dim(),
            m.layout.obs_dim
        )));
    }
    if let Some(n) = &m.obs_norm {
        check_statistics("obs_norm", &n.rms).map_err(&bad)?;
        if !(n.clip.is_finite() && n.clip > 0.0 && n.epsilon.is_finite() && n.epsilon >= 0.0) {
            return Err(bad(format!(
                "obs_norm has clip {} and epsilon {}; expected a positive clip and epsilon >= 0",
                n.clip, n.epsilon
            )));
        }
    }
    if let Some(r) = &m.reward_norm {
        check_statistics("reward_norm", r).map_err(&bad)?;
    }
    Ok(m)
}

/// Running statistics a policy can normalise with: finite means, finite variances >= 0, a
/// positive count.
fn check_statistics(name: &str, rms: &RunningMeanStd) -> std::result::Result<(), String> {
    if let Some(i) = rms.mean.iter().position(|v| !v.is_finite()) {
        return Err(format!(
            "{name}.rms.mean[{i}] is {}; expected a finite mean",
            rms.mean[i]
        ));
    }
    if let Some(i) = rms.var.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err(format!(
            "{name}.rms.var[{i}] is {}; expected a variance: finite and >= 0",
            rms.var[i]
        ));
    }
    if !(rms.count.is_finite() && rms.count > 0.0) {
        return Err(format!(
            "{name}.rms.count is {}; expected a positive count",
            rms.count
        ));
    }
    Ok(())
}

fn check_obs_dim(dir: &Path, m: &Manifest, expected: Option<usize>) -> Result<()> {
    match expected {
        Some(e) if e != m.layout.obs_dim => Err(RlError::ObsDimMismatch {
            path: dir.join(MANIFEST_FILE),
            expected: e,
            found: m.layout.obs_dim,
        }),
        _ => Ok(()),
    }
}

fn write_manifest(dir: &Path, m: &Manifest) -> Result<()> {
    let json = serde_json::to_vec_pretty(m)
        .map_err(|e| RlError::Config(format!("cannot serialise the manifest: {e}")))?;
    write_atomic(&dir.join(MANIFEST_FILE), &json)
}

fn named(net: &PolicyNet) -> Vec<(String, Tensor)> {
    net.named_tensors()
        .into_iter()
        .map(|(n, t)| (n, t.clone()))
        .collect()
}

/// Creates `dir` and writes `net`'s weights into it.
fn save_weights(dir: &Path, net: &PolicyNet) -> Result<FileDigest> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    write_tensors(dir, WEIGHTS_FILE, &named(net))
}

/// The manifest of `dir`, refused if its observation size is not `expected_obs_dim`.
fn read_checked_manifest(dir: &Path, expected_obs_dim: Option<usize>) -> Result<Manifest> {
    let m = read_manifest(dir)?;
    check_obs_dim(dir, &m, expected_obs_dim)?;
    Ok(m)
}

impl Manifest {
    /// The manifest of a bare policy: no hyperparameters, counters, optimizer or RNG state.
    fn policy(
        layout: NetLayout,
        tanh_impl: TanhImpl,
        obs_norm: Option<ObsNormalizer>,
        weights: FileDigest,
        metadata: serde_json::Value,
    ) -> Manifest {
        Manifest {
            format: FORMAT.into(),
            format_version: FORMAT_VERSION,
            crate_version: env!("CARGO_PKG_VERSION").into(),
            layout,
            tanh_impl,
            config: None,
            num_timesteps: 0,
            n_rollouts: 0,
            n_updates: 0,
            seed: 0,
            obs_norm,
            reward_norm: None,
            weights,
            optimizer: None,
            rng: None,
            metadata,
        }
    }
}

impl Policy {
    /// Saves the policy (weights, observation statistics, `metadata`) to `dir`, creating it.
    pub fn save(&self, dir: impl AsRef<Path>, metadata: serde_json::Value) -> Result<()> {
        let dir = dir.as_ref();
        let weights = save_weights(dir, self.net())?;
        write_manifest(
            dir,
            &Manifest::policy(
                self.net().layout().clone(),
                self.net().tanh_impl(),
                self.obs_normalizer().cloned(),
                weights,
                metadata,
            ),
        )
    }

    /// Loads a policy saved by [`Policy::save`] or [`Ppo::save`]. With `expected_obs_dim`,
    /// a policy trained on another observation size is an [`RlError::ObsDimMismatch`].
    pub fn load(
        dir: impl AsRef<Path>,
        expected_obs_dim: Option<usize>,
    ) -> Result<(Self, Manifest)> {
        let dir = dir.as_ref();
        let m = read_checked_manifest(dir, expected_obs_dim)?;
        let tensors = read_tensors(dir, &m.weights, &m.layout.parameters(), "policy weights")?;
        let net = PolicyNet::from_tensors(m.layout.clone(), tensors, m.tanh_impl)?;
        let policy = Policy::new(net, m.obs_norm.clone())?;
        Ok((policy, m))
    }
}

impl Ppo {
    /// Saves a trainer checkpoint to `dir` (created): the policy files plus Adam's moments,
    /// the return statistics and the RNG positions, so [`Ppo::load`] can resume. The
    /// directory also loads as a [`Policy`].
    pub fn save(&self, dir: impl AsRef<Path>, metadata: serde_json::Value) -> Result<()> {
        let dir = dir.as_ref();
        let weights = save_weights(dir, &self.ac.detached())?;
        let mut moments = Vec::new();
        for ((name, shape), (m, v)) in self
            .ac
            .layout()
            .parameters()
            .into_iter()
            .zip(self.adam.m.iter().zip(&self.adam.v))
        {
            let dev = Device::Cpu;
            moments.push((
                format!("exp_avg.{name}"),
                Tensor::from_slice(m, shape.as_slice(), &dev)?,
            ));
            moments.push((
                format!("exp_avg_sq.{name}"),
                Tensor::from_slice(v, shape.as_slice(), &dev)?,
            ));
        }
        let opt = write_tensors(dir, OPTIMIZER_FILE, &moments)?;
        write_manifest(
            dir,
            &Manifest {
                config: Some(self.config.clone()),
                num_timesteps: self.num_timesteps,
                n_rollouts: self.n_rollouts,
                n_updates: self.n_updates,
                seed: self.config.seed,
                reward_norm: self.reward_norm.as_ref().map(|r| r.rms.clone()),
                optimizer: Some(OptimizerEntry {
                    file: opt,
                    step: self.adam.step,
                }),
                rng: Some(RngStates {
                    sample: rng_state(&self.sample_rng, self.config.seed),
                    shuffle: rng_state(&self.shuffle_rng, self.config.seed),
                }),
                ..Manifest::policy(
                    self.ac.layout().clone(),
                    self.config.tanh_impl,
                    self.obs_norm.clone(),
                    weights,
                    metadata,
                )
            },
        )
    }

    /// Loads a trainer checkpoint written by [`Ppo::save`] to resume training: weights, Adam
    /// moments, normalisation statistics, RNG positions and counters. The envs are reset
    /// when training resumes (episodes in progress at the save are not continued).
    pub fn load(
        dir: impl AsRef<Path>,
        expected_obs_dim: Option<usize>,
    ) -> Result<(Self, Manifest)> {
        let dir = dir.as_ref();
        let m = read_checked_manifest(dir, expected_obs_dim)?;
        let mpath = dir.join(MANIFEST_FILE);
        let bad = |reason: &str| RlError::Manifest {
            path: mpath.clone(),
            reason: reason.to_string(),
        };
        let config = m.config.clone().ok_or_else(|| {
            bad("no hyperparameters: this is a bare policy, not a trainer checkpoint")
        })?;
        config.validate()?;
        if config.pi_layers != m.layout.pi_layers || config.vf_layers != m.layout.vf_layers {
            return Err(bad(
                "the hyperparameters' layers differ from the network layout",
            ));
        }
        let params = m.layout.parameters();
        let tensors = read_tensors(dir, &m.weights, &params, "policy weights")?;
        let ac = ActorCritic::from_tensors(m.layout.clone(), &tensors, config.tanh_impl)?;
        let opt = m
            .optimizer
            .as_ref()
            .ok_or_else(|| bad("no optimizer state: cannot resume"))?;
        let names: Vec<(String, Vec<usize>)> = params
            .iter()
            .flat_map(|(n, s)| {
                [
                    (format!("exp_avg.{n}"), s.clone()),
                    (format!("exp_avg_sq.{n}"), s.clone()),
                ]
            })
            .collect();
        let moments = read_tensors(dir, &opt.file, &names, "optimizer state")?;
        let mut adam = Adam::new(
            &[],
            config.learning_rate,
            config.adam_beta1,
            config.adam_beta2,
            config.adam_eps,
        );
        adam.step = opt.step;
        for pair in moments.chunks_exact(2) {
            adam.m.push(pair[0].flatten_all()?.to_vec1()?);
            adam.v.push(pair[1].flatten_all()?.to_vec1()?);
        }
        let mut ppo = Ppo::from_parts(config, ac, Some(adam));
        if ppo.config.normalize_obs {
            ppo.obs_norm = Some(
                m.obs_norm
                    .clone()
                    .ok_or_else(|| bad("normalize_obs is set but no statistics were saved"))?,
            );
        }
        if let (Some(r), Some(rms)) = (&mut ppo.reward_norm, &m.reward_norm) {
            r.rms = rms.clone();
        }
        if let Some(rng) = &m.rng {
            ppo.sample_rng = rng_from_state(&rng.sample).ok_or_else(|| bad("bad RNG state"))?;
            ppo.shuffle_rng = rng_from_state(&rng.shuffle).ok_or_else(|| bad("bad RNG state"))?;
        }
        ppo.num_timesteps = m.num_timesteps;
        ppo.n_rollouts = m.n_rollouts;
        ppo.n_updates = m.n_updates;
        Ok((ppo, m))
    }
}
