//! The actor-critic: SB3's `ActorCriticPolicy` with `net_arch=dict(pi=[..], vf=[..])`, tanh.
//!
//! * Two separate MLPs on the (normalised) observation: the policy net feeds the action head
//!   (the Gaussian mean), the value net feeds the value head. No shared layers.
//! * Diagonal Gaussian with a state-independent `log_std` parameter (SB3
//!   `DiagGaussianDistribution`, in [`crate::gaussian`]).
//! * Orthogonal initialisation (`ortho_init=True`): gain √2 for the hidden layers, 0.01 for the
//!   action head, 1.0 for the value head, zero biases. [`orthogonal`] reproduces
//!   `torch.nn.init.orthogonal_` (QR of a Gaussian matrix with the signs fixed so that R has a
//!   positive diagonal; done here by modified Gram–Schmidt, twice, in `f64`) with our own
//!   seeded RNG, since candle's cannot be seeded.
//! * Weights are `[out, in]` and tensors carry SB3's `state_dict` names
//!   (`mlp_extractor.policy_net.0.weight`, …, `action_net.bias`, `value_net.weight`,
//!   `log_std`), so weight files interoperate with SB3 models.
//!
//! [`ActorCritic`] holds trainable [`Var`]s; [`PolicyNet`] is the same network on plain tensors
//! (no graph is recorded when it has detached tensors), used for rollouts and deployment;
//! [`Policy`] is a `PolicyNet` plus frozen observation normalisation: what is saved and deployed.

use candle_core::{DType, Device, Tensor, Var};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Result, RlError};
use crate::gaussian::{gaussian_entropy, gaussian_log_prob};
use crate::init::{orthogonal, torch_default_uniform};
use crate::normalize::ObsNormalizer;
use crate::ops::{self, TanhImpl};

/// The shape of the actor-critic.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct NetLayout {
    /// Observation size.
    pub obs_dim: usize,
    /// Action size.
    pub act_dim: usize,
    /// Hidden sizes of the policy MLP.
    pub pi_layers: Vec<usize>,
    /// Hidden sizes of the value MLP.
    pub vf_layers: Vec<usize>,
}

impl NetLayout {
    /// Every parameter's SB3 name and shape, in the crate's canonical order: policy hidden
    /// layers, action head, value hidden layers, value head, `log_std`.
    pub fn parameters(&self) -> Vec<(String, Vec<usize>)> {
        let mut out = Vec::new();
        let hidden = |prefix: &str, layers: &[usize], out: &mut Vec<(String, Vec<usize>)>| {
            let mut fan_in = self.obs_dim;
            for (k, &h) in layers.iter().enumerate() {
                out.push((
                    format!("mlp_extractor.{prefix}.{}.weight", 2 * k),
                    vec![h, fan_in],
                ));
                out.push((format!("mlp_extractor.{prefix}.{}.bias", 2 * k), vec![h]));
                fan_in = h;
            }
            fan_in
        };
        let last_pi = hidden("policy_net", &self.pi_layers, &mut out);
        out.push(("action_net.weight".into(), vec![self.act_dim, last_pi]));
        out.push(("action_net.bias".into(), vec![self.act_dim]));
        let last_vf = hidden("value_net", &self.vf_layers, &mut out);
        out.push(("value_net.weight".into(), vec![1, last_vf]));
        out.push(("value_net.bias".into(), vec![1]));
        out.push(("log_std".into(), vec![self.act_dim]));
        out
    }

    /// Number of scalar parameters.
    pub fn num_parameters(&self) -> usize {
        self.parameters()
            .iter()
            .map(|(_, s)| s.iter().product::<usize>())
            .sum()
    }
}

/// The actor-critic on tensors: inference, and the training forward pass when the tensors
/// are a [`ActorCritic`]'s variables.
#[derive(Debug, Clone)]
pub struct PolicyNet {
    layout: NetLayout,
    /// Tensors in [`NetLayout::parameters`] order.
    tensors: Vec<Tensor>,
    tanh: TanhImpl,
}

fn linear(x: &Tensor, w: &Tensor, b: &Tensor) -> candle_core::Result<Tensor> {
    x.matmul(&w.t()?)?.broadcast_add(b)
}

impl PolicyNet {
    /// Builds the network from tensors in [`NetLayout::parameters`] order, checking shapes.
    pub fn from_tensors(layout: NetLayout, tensors: Vec<Tensor>, tanh: TanhImpl) -> Result<Self> {
        let params = layout.parameters();
        if params.len() != tensors.len() {
            return Err(RlError::Config(format!(
                "{} tensors for {} parameters",
                tensors.len(),
                params.len()
            )));
        }
        for ((name, shape), t) in params.iter().zip(&tensors) {
            if t.dims() != shape.as_slice() || t.dtype() != DType::F32 {
                return Err(RlError::Config(format!(
                    "parameter {name}: expected f32 {shape:?}, got {:?} {:?}",
                    t.dtype(),
                    t.dims()
                )));
            }
        }
        Ok(Self {
            layout,
            tensors,
            tanh,
        })
    }

    /// The network's shape.
    pub fn layout(&self) -> &NetLayout {
        &self.layout
    }

    /// Observation size.
    pub fn obs_dim(&self) -> usize {
        self.layout.obs_dim
    }

    /// Action size.
    pub fn act_dim(&self) -> usize {
        self.layout.act_dim
    }

    /// How the hidden layers compute tanh.
    pub fn tanh_impl(&self) -> TanhImpl {
        self.tanh
    }

    /// The parameters with their SB3 names, in canonical order.
    pub fn named_tensors(&self) -> Vec<(String, &Tensor)> {
        self.layout
            .parameters()
            .into_iter()
            .map(|(n, _)| n)
            .zip(&self.tensors)
            .collect()
    }

    /// A deep copy with no graph attached (frozen weights).
    pub fn snapshot(&self) -> Result<Self> {
        let tensors = self
            .tensors
            .iter()
            .map(|t| t.detach().copy().map(|c| c.detach()))
            .collect::<candle_core::Result<_>>()?;
        Ok(Self {
            layout: self.layout.clone(),
            tensors,
            tanh: self.tanh,
        })
    }

    fn pi_range(&self) -> (usize, usize) {
        (0, 2 * self.layout.pi_layers.len())
    }

    fn vf_range(&self) -> (usize, usize) {
        let start = 2 * self.layout.pi_layers.len() + 2;
        (start, start + 2 * self.layout.vf_layers.len())
    }

    fn mlp(&self, obs: &Tensor, (start, end): (usize, usize)) -> Result<Tensor> {
        let mut h = obs.clone();
        for k in (start..end).step_by(2) {
            let z = h.matmul(&self.tensors[k].t()?)?;
            h = ops::bias_tanh(&z, &self.tensors[k + 1], self.tanh)?;
        }
        Ok(h)
    }

    /// The Gaussian mean, `[B, act_dim]`, of observations `[B, obs_dim]`.
    pub fn action_mean(&self, obs: &Tensor) -> Result<Tensor> {
        let (_, end) = self.pi_range();
        let h = self.mlp(obs, self.pi_range())?;
        Ok(linear(&h, &self.tensors[end], &self.tensors[end + 1])?)
    }

    /// The value, `[B]`, of observations `[B, obs_dim]`.
    pub fn value(&self, obs: &Tensor) -> Result<Tensor> {
        let (_, end) = self.vf_range();
        let h = self.mlp(obs, self.vf_range())?;
        Ok(linear(&h, &self.tensors[end], &self.tensors[end + 1])?.squeeze(1)?)
    }

    /// `log_std`, `[act_dim]`.
    pub fn log_std(&self) -> &Tensor {
        &self.tensors[self.tensors.len() - 1]
    }

    /// Log-probabilities `[B]` of `actions` (unclipped), values `[B]` and the entropy (scalar):
    /// SB3's `evaluate_actions`.
    pub fn evaluate_actions(
        &self,
        obs: &Tensor,
        actions: &Tensor,
    ) -> Result<(Tensor, Tensor, Tensor)> {
        let mean = self.action_mean(obs)?;
        let log_prob = gaussian_log_prob(actions, &mean, self.log_std())?;
        let value = self.value(obs)?;
        Ok((log_prob, value, gaussian_entropy(self.log_std())?))
    }
}

/// The trainable actor-critic (candle [`Var`]s).
#[derive(Debug, Clone)]
pub struct ActorCritic {
    layout: NetLayout,
    vars: Vec<Var>,
    tanh: TanhImpl,
}

impl ActorCritic {
    /// A freshly initialised actor-critic (see the module docs), drawing from `rng`.
    pub fn new<R: Rng + ?Sized>(
        layout: NetLayout,
        log_std_init: f64,
        ortho_init: bool,
        tanh: TanhImpl,
        rng: &mut R,
    ) -> Result<Self> {
        let dev = Device::Cpu;
        let n_pi = 2 * layout.pi_layers.len();
        let vf = 2 * layout.pi_layers.len() + 2;
        let n_vf = 2 * layout.vf_layers.len();
        let mut vars = Vec::new();
        for (k, (name, shape)) in layout.parameters().into_iter().enumerate() {
            let data: Vec<f32> = if name == "log_std" {
                vec![log_std_init as f32; shape[0]]
            } else if shape.len() == 1 {
                if ortho_init {
                    vec![0.0; shape[0]]
                } else {
                    // The bias follows its weight, whose fan-in sets the bound.
                    let fan_in = vars.last().map_or(layout.obs_dim, |v: &Var| v.dims()[1]);
                    torch_default_uniform(shape[0], fan_in, rng)
                }
            } else if ortho_init {
                let gain = if k < n_pi || (k >= vf && k < vf + n_vf) {
                    std::f64::consts::SQRT_2
                } else if k == n_pi {
                    0.01
                } else {
                    1.0
                };
                orthogonal(shape[0], shape[1], gain, rng)
            } else {
                torch_default_uniform(shape[0] * shape[1], shape[1], rng)
            };
            vars.push(Var::from_vec(data, shape.as_slice(), &dev)?);
        }
        Ok(Self { layout, vars, tanh })
    }

    /// An actor-critic holding copies of `tensors` (in [`NetLayout::parameters`] order).
    pub fn from_tensors(layout: NetLayout, tensors: &[Tensor], tanh: TanhImpl) -> Result<Self> {
        let net = PolicyNet::from_tensors(layout, tensors.to_vec(), tanh)?;
        let vars = net
            .tensors
            .iter()
            .map(Var::from_tensor)
            .collect::<candle_core::Result<_>>()?;
        Ok(Self {
            layout: net.layout,
            vars,
            tanh,
        })
    }

    /// The network's shape.
    pub fn layout(&self) -> &NetLayout {
        &self.layout
    }

    /// The variables, in [`NetLayout::parameters`] order.
    pub fn vars(&self) -> &[Var] {
        &self.vars
    }

    /// The network on the variables themselves: its forward pass records the graph for
    /// backpropagation.
    pub fn trainable(&self) -> PolicyNet {
        PolicyNet {
            layout: self.layout.clone(),
            tensors: self.vars.iter().map(|v| v.as_tensor().clone()).collect(),
            tanh: self.tanh,
        }
    }

    /// The network on detached views of the variables (shared storage, no graph): sees later
    /// updates of the variables. Used for rollouts.
    pub fn detached(&self) -> PolicyNet {
        PolicyNet {
            layout: self.layout.clone(),
            tensors: self.vars.iter().map(|v| v.as_tensor().detach()).collect(),
            tanh: self.tanh,
        }
    }

    /// A frozen deep copy of the network.
    pub fn snapshot(&self) -> Result<PolicyNet> {
        self.detached().snapshot()
    }
}

/// A deployable policy: the network and its frozen observation normaliser.
#[derive(Debug, Clone)]
pub struct Policy {
    net: PolicyNet,
    obs_norm: Option<ObsNormalizer>,
}

impl Policy {
    /// Wraps a network (its tensors should be detached, e.g. from [`ActorCritic::snapshot`])
    /// and optional observation statistics.
    pub fn new(net: PolicyNet, obs_norm: Option<ObsNormalizer>) -> Result<Self> {
        if let Some(n) = obs_norm.as_ref().filter(|n| n.rms.dim() != net.obs_dim()) {
            return Err(RlError::Config(format!(
                "observation statistics have size {}, the network takes {}",
                n.rms.dim(),
                net.obs_dim()
            )));
        }
        Ok(Self { net, obs_norm })
    }

    /// The network.
    pub fn net(&self) -> &PolicyNet {
        &self.net
    }

    /// The frozen observation normaliser, if the policy was trained with one.
    pub fn obs_normalizer(&self) -> Option<&ObsNormalizer> {
        self.obs_norm.as_ref()
    }

    /// Observation size.
    pub fn obs_dim(&self) -> usize {
        self.net.obs_dim()
    }

    /// Action size.
    pub fn act_dim(&self) -> usize {
        self.net.act_dim()
    }

    fn input(&self, obs: &[f32]) -> Result<Tensor> {
        if obs.is_empty() || obs.len() % self.obs_dim() != 0 {
            return Err(RlError::Env(format!(
                "observation of size {} for a policy taking {}",
                obs.len(),
                self.obs_dim()
            )));
        }
        let rows = obs.len() / self.obs_dim();
        let t = match &self.obs_norm {
            Some(n) => Tensor::from_vec(n.normalize(obs), (rows, self.obs_dim()), &Device::Cpu)?,
            None => Tensor::from_slice(obs, (rows, self.obs_dim()), &Device::Cpu)?,
        };
        Ok(t)
    }

    /// The Gaussian mean (unclipped) for one or more raw observations (row-major).
    pub fn mean_action(&self, obs: &[f32]) -> Result<Vec<f32>> {
        let x = self.input(obs)?;
        Ok(self.net.action_mean(&x)?.flatten_all()?.to_vec1()?)
    }

    /// The deterministic action (the mean, clipped to `[-1, 1]`) for one or more raw
    /// observations: SB3's `predict(obs, deterministic=True)`.
    pub fn act_deterministic(&self, obs: &[f32]) -> Result<Vec<f32>> {
        let mut a = self.mean_action(obs)?;
        a.iter_mut().for_each(|x| *x = x.clamp(-1.0, 1.0));
        Ok(a)
    }

    /// The value estimate(s) of one or more raw observations (in the units of the training
    /// rewards, i.e. scaled if reward normalisation was on).
    pub fn value(&self, obs: &[f32]) -> Result<Vec<f32>> {
        let x = self.input(obs)?;
        Ok(self.net.value(&x)?.to_vec1()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn layout_names_match_sb3() {
        let l = NetLayout {
            obs_dim: 3,
            act_dim: 1,
            pi_layers: vec![4, 5],
            vf_layers: vec![6],
        };
        let names: Vec<String> = l.parameters().into_iter().map(|(n, _)| n).collect();
        assert_eq!(
            names,
            [
                "mlp_extractor.policy_net.0.weight",
                "mlp_extractor.policy_net.0.bias",
                "mlp_extractor.policy_net.2.weight",
                "mlp_extractor.policy_net.2.bias",
                "action_net.weight",
                "action_net.bias",
                "mlp_extractor.value_net.0.weight",
                "mlp_extractor.value_net.0.bias",
                "value_net.weight",
                "value_net.bias",
                "log_std"
            ]
        );
        assert_eq!(
            l.num_parameters(),
            3 * 4 + 4 + 4 * 5 + 5 + 5 + 1 + 3 * 6 + 6 + 6 + 1 + 1
        );
    }

    #[test]
    fn init_gains_and_zero_biases() -> Result<()> {
        let l = NetLayout {
            obs_dim: 3,
            act_dim: 1,
            pi_layers: vec![8],
            vf_layers: vec![8],
        };
        let ac = ActorCritic::new(
            l,
            0.0,
            true,
            TanhImpl::Fused,
            &mut ChaCha8Rng::seed_from_u64(1),
        )?;
        let net = ac.snapshot()?;
        let named = net.named_tensors();
        let norm = |t: &Tensor| -> f64 {
            t.sqr()
                .unwrap()
                .sum_all()
                .unwrap()
                .to_scalar::<f32>()
                .unwrap() as f64
        };
        // [8,3] with gain sqrt2: 3 orthonormal columns -> squared Frobenius 3*2.
        assert!((norm(named[0].1) - 6.0).abs() < 1e-4);
        assert_eq!(norm(named[1].1), 0.0);
        // action head [1,8], gain 0.01 -> one unit row * 0.01.
        assert!((norm(named[2].1) - 1e-4).abs() < 1e-8);
        // value head gain 1.
        assert!((norm(named[6].1) - 1.0).abs() < 1e-5);
        assert_eq!(net.log_std().to_vec1::<f32>()?, vec![0.0]);
        Ok(())
    }
}
