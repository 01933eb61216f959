//! Observation modules (the paper's Appendix "Training Hyperparameters"):
//! - vectors (XYZEnv, XYXYEnv): an MLP, [256, 256] then 256;
//! - LiDAR (RGBZoneEnv): a 1-D CNN with [32, 64] channels, kernel 5, stride 1, circular padding
//!   and average-pooling 2 after each convolution, plus a linear 64 for proprioception, then a
//!   linear 512;
//! - grids (FalloutWorld): a 2-D CNN with [16, 32, 32, 64] channels, 5×5 stride 2 first, then
//!   3×3 stride 1, no padding.
//!
//! ReLU throughout. The naive baselines append the task's parameters to the MLP input (vectors),
//! the proprioception input (LiDAR) or the flattened convolution output (grids).
//!
//! Grids may also read the map through the task ([`NetConfig::grid_task_film`], not the
//! paper's): the sequence embedding scales and shifts the first convolution's channels (FiLM)
//! before their ReLU, and that convolution also reads where each of its cells lies. The
//! paper's CNN sees the radiation before it knows which threshold matters, so it cannot mark
//! the cells a detour must go around; a shifted `relu(w·rad − θ)` or `relu(x − x_goal)` can.

use burn::module::{Module, Param};
use burn::nn::conv::{Conv1d, Conv1dConfig, Conv2d, Conv2dConfig};
use burn::nn::pool::{AvgPool1d, AvgPool1dConfig};
use burn::nn::{Initializer, PaddingConfig1d, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::relu;
use burn::tensor::{Int, TensorData};
use proto::ObsSpace;

use crate::config::NetConfig;
use crate::layers::{Mlp, linear};

#[derive(Module, Debug)]
pub struct ObservationModule {
    pub mlp: Option<Mlp>,
    pub convs1d: Vec<Conv1d>,
    pub pool: Option<AvgPool1d>,
    pub proprio: Option<burn::nn::Linear>,
    pub convs2d: Vec<Conv2d>,
    pub head: Option<burn::nn::Linear>,
    /// Layout of the flat observation.
    pub bins: usize,
    pub channels: usize,
    pub proprio_len: usize,
    pub height: usize,
    pub width: usize,
    /// Grids: each channel's centroid is appended ([`NetConfig::grid_coordinates`]).
    pub coordinates: bool,
    /// Grids: the radius of the window around the agent appended ([`NetConfig::grid_window`]).
    pub window: usize,
    /// Grids: the sequence embedding → the first convolution's per-channel scales and offsets
    /// (`2·c₁`), zero at initialisation ([`NetConfig::grid_task_film`]).
    pub task_film: Option<burn::nn::Linear>,
    /// Grids with [`ObservationModule::task_film`]: each first-convolution channel's weights on
    /// its output cell's `(x, y)` in `[-1, 1]` (`[2, c₁]`, zero at initialisation).
    pub task_position: Option<Param<Tensor<2>>>,
    pub out_dim: usize,
}

fn conv_out(len: usize, kernel: usize, stride: usize) -> usize {
    (len - kernel) / stride + 1
}

/// Cell `i` of `n` mapped onto `[-1, 1]` (0 for a single cell).
pub(crate) fn unit_coordinate(i: usize, n: usize) -> f32 {
    if n > 1 {
        2.0 * i as f32 / (n - 1) as f32 - 1.0
    } else {
        0.0
    }
}

/// The centre of each output cell of a valid `k × k`, stride-`s` convolution over an `h × w`
/// map, as `(x, y)` in `[-1, 1]` of the input map: `[ho·wo, 2]`, row-major.
pub fn output_coordinates(
    ho: usize,
    wo: usize,
    h: usize,
    w: usize,
    k: usize,
    s: usize,
    device: &Device,
) -> Tensor<2> {
    let mut v = Vec::with_capacity(ho * wo * 2);
    for oy in 0..ho {
        for ox in 0..wo {
            v.extend([
                unit_coordinate(ox * s + k / 2, w),
                unit_coordinate(oy * s + k / 2, h),
            ]);
        }
    }
    Tensor::from_data(TensorData::new(v, [ho * wo, 2]), device)
}

/// Patch indices of a valid `k × k`, stride-`s` convolution over a flattened `h × w` map with
/// `c` channels, stored `(c, y, x)` when `channels_first`, else `(y, x, c)`: one row of
/// `k·k·c` indices per output cell (row-major), each row in `(dy, dx, c)` order.
pub fn patch_indices(
    h: usize,
    w: usize,
    c: usize,
    k: usize,
    s: usize,
    channels_first: bool,
) -> Vec<i64> {
    let (ho, wo) = (conv_out(h, k, s), conv_out(w, k, s));
    let mut v = Vec::with_capacity(ho * wo * k * k * c);
    for oy in 0..ho {
        for ox in 0..wo {
            for dy in 0..k {
                for dx in 0..k {
                    let (y, x) = (oy * s + dy, ox * s + dx);
                    for ch in 0..c {
                        let i = if channels_first {
                            (ch * h + y) * w + x
                        } else {
                            (y * w + x) * c + ch
                        };
                        v.push(i as i64);
                    }
                }
            }
        }
    }
    v
}

impl ObservationModule {
    pub fn new(config: &NetConfig, device: &Device) -> Self {
        let s = &config.sizes;
        let gain = 2f64.sqrt();
        let extra = if config.method.appends_params() {
            config.task_params_len()
        } else {
            0
        };
        let init = Initializer::Orthogonal { gain };
        let empty = ObservationModule {
            mlp: None,
            convs1d: Vec::new(),
            pool: None,
            proprio: None,
            convs2d: Vec::new(),
            head: None,
            bins: 0,
            channels: 0,
            proprio_len: 0,
            height: 0,
            width: 0,
            coordinates: false,
            window: 0,
            task_film: None,
            task_position: None,
            out_dim: 0,
        };
        match config.obs {
            ObsSpace::Vector { dim } => {
                let mut sizes = vec![dim + extra];
                sizes.extend(&s.obs_mlp);
                let mlp = Mlp::new(&sizes, true, gain, device);
                ObservationModule {
                    out_dim: mlp.out_dim(),
                    mlp: Some(mlp),
                    ..empty
                }
            }
            ObsSpace::Lidar {
                bins,
                channels,
                proprio,
            } => {
                let mut c_in = channels;
                let mut len = bins;
                let mut convs = Vec::new();
                for &c in &s.lidar_channels {
                    // Circular padding is applied by hand before each convolution.
                    let mut conv = Conv1dConfig::new(c_in, c, 5)
                        .with_padding(PaddingConfig1d::Valid)
                        .init(device);
                    conv.weight = init.init_with([c, c_in, 5], Some(c_in * 5), Some(c * 5), device);
                    conv.bias = Some(Initializer::Zeros.init([c], device));
                    convs.push(conv);
                    c_in = c;
                    len /= 2;
                }
                let flat = c_in * len;
                let proprio_layer = linear(proprio + extra, s.lidar_proprio, gain, device);
                let head = linear(flat + s.lidar_proprio, s.lidar_out, gain, device);
                ObservationModule {
                    convs1d: convs,
                    pool: Some(AvgPool1dConfig::new(2).with_stride(2).init()),
                    proprio: Some(proprio_layer),
                    head: Some(head),
                    bins,
                    channels,
                    proprio_len: proprio,
                    out_dim: s.lidar_out,
                    ..empty
                }
            }
            ObsSpace::Grid {
                channels,
                height,
                width,
            } => {
                let mut convs = Vec::new();
                let (mut h, mut w, mut c_in) = (height, width, channels);
                for (i, &c) in s.grid_channels.iter().enumerate() {
                    let (k, stride) = if i == 0 { (5, 2) } else { (3, 1) };
                    let mut conv = Conv2dConfig::new([c_in, c], [k, k])
                        .with_stride([stride, stride])
                        .with_padding(PaddingConfig2d::Valid)
                        .init(device);
                    conv.weight = init.init_with(
                        [c, c_in, k, k],
                        Some(c_in * k * k),
                        Some(c * k * k),
                        device,
                    );
                    conv.bias = Some(Initializer::Zeros.init([c], device));
                    convs.push(conv);
                    h = conv_out(h, k, stride);
                    w = conv_out(w, k, stride);
                    c_in = c;
                }
                let centroids = if config.grid_coordinates {
                    2 * channels
                } else {
                    0
                };
                let side = 2 * config.grid_window + 1;
                let window = if config.grid_window > 0 {
                    (channels + 1) * side * side
                } else {
                    0
                };
                let first = s.grid_channels.first().copied().unwrap_or(0);
                let (task_film, task_position) = if config.grid_task_film && first > 0 {
                    let zeros = Initializer::Zeros;
                    let film = burn::nn::Linear {
                        weight: zeros.init([s.gru, 2 * first], device),
                        bias: Some(zeros.init([2 * first], device)),
                    };
                    (Some(film), Some(zeros.init([2, first], device)))
                } else {
                    (None, None)
                };
                ObservationModule {
                    convs2d: convs,
                    channels,
                    height,
                    width,
                    coordinates: config.grid_coordinates,
                    window: config.grid_window,
                    task_film,
                    task_position,
                    out_dim: c_in * h * w + centroids + window + extra,
                    ..empty
                }
            }
        }
    }

    /// The grid CNN on `obs` `[batch, c·h·w]` (stored `(c, y, x)`), flattened `(c, y, x)` as
    /// burn's `Conv2d` would give it. Each convolution runs as a gather of its patches and one
    /// matmul with the same `Conv2d` weights: burn-flex's `conv2d` is slow on thousands of
    /// tiny maps (its first layer ran at 2.6 GFLOP/s here). Same function, same gradients
    /// (`tests/gradients.rs` compares both); a FalloutWorld PPO update takes 11% less time.
    /// With [`ObservationModule::task_film`], `film` holds each sample's `(γ, β)` `[batch, 2·c₁]`:
    /// the first layer's channels become `relu((1 + γ)·(conv + P·(x, y)) + β)`.
    fn grid_convolutions(&self, obs: Tensor<2>, film: Option<Tensor<2>>) -> Tensor<2> {
        let [b, _] = obs.dims();
        let device = obs.device();
        let (mut h, mut w, mut c) = (self.height, self.width, self.channels);
        let mut x = obs;
        for (i, conv) in self.convs2d.iter().enumerate() {
            let [k, s] = [conv.kernel_size[0], conv.stride[0]];
            let weight = conv.weight.val();
            let [c_out, c_in, _, _] = weight.dims();
            let (ho, wo) = (conv_out(h, k, s), conv_out(w, k, s));
            let idx = Tensor::<1, Int>::from_data(
                TensorData::new(patch_indices(h, w, c, k, s, i == 0), [ho * wo * k * k * c]),
                &device,
            );
            let patches = x.select(1, idx).reshape([b * ho * wo, k * k * c_in]);
            let kernel = weight.permute([2, 3, 1, 0]).reshape([k * k * c_in, c_out]);
            let mut y = patches.matmul(kernel);
            if let Some(bias) = &conv.bias {
                y = y + bias.val().unsqueeze_dim(0);
            }
            if let (0, Some(film), Some(position)) = (i, &film, &self.task_position) {
                let cells = output_coordinates(ho, wo, h, w, k, s, &device);
                let y3 =
                    y.reshape([b, ho * wo, c_out]) + cells.matmul(position.val()).unsqueeze_dim(0);
                let gamma = film.clone().slice([0..b, 0..c_out]).add_scalar(1.0);
                let beta = film.clone().slice([0..b, c_out..2 * c_out]);
                y = (y3 * gamma.unsqueeze_dim(1) + beta.unsqueeze_dim(1))
                    .reshape([b * ho * wo, c_out]);
            }
            x = relu(y).reshape([b, ho * wo * c_out]);
            (h, w, c) = (ho, wo, c_out);
        }
        if self.convs2d.is_empty() {
            return x;
        }
        x.reshape([b, h, w, c])
            .permute([0, 3, 1, 2])
            .reshape([b, c * h * w])
    }

    /// Each channel's centroid on `obs` `[batch, c·h·w]` (stored `(c, y, x)`): `[batch, 2c]`,
    /// `(x, y)` per channel scaled to `[-1, 1]`, `(0, 0)` for an empty channel. A one-hot
    /// channel gives its cell exactly, which a CNN without padding has to learn to read off.
    pub fn grid_centroids(&self, obs: Tensor<2>) -> Tensor<2> {
        let [b, _] = obs.dims();
        let (c, h, w) = (self.channels, self.height, self.width);
        // Columns x, y and 1 (the mass) for every cell, row-major.
        let mut moments = Vec::with_capacity(h * w * 3);
        for y in 0..h {
            for x in 0..w {
                moments.extend([unit_coordinate(x, w), unit_coordinate(y, h), 1.0]);
            }
        }
        let moments = Tensor::<2>::from_data(TensorData::new(moments, [h * w, 3]), &obs.device());
        let m = obs.reshape([b * c, h * w]).matmul(moments);
        let mass = m.clone().slice([0..b * c, 2..3]).abs().clamp_min(1e-6);
        (m.slice([0..b * c, 0..2]) / mass).reshape([b, 2 * c])
    }

    /// The window of radius `r` around the agent on `obs` `[batch, c·h·w]` (stored
    /// `(c, y, x)`): for each channel the `(2r+1)²` cells `(x + dx, y + dy)` around channel
    /// 0's first largest cell, `dy` then `dx` from `−r` to `r`, zero outside the grid, then
    /// 1 or 0 for each cell inside or outside: `[batch, (c + 1)·(2r+1)²]`. Gives the network
    /// what surrounds the agent without locating it in the map first.
    pub fn grid_window(&self, obs: Tensor<2>) -> Tensor<2> {
        let [b, _] = obs.dims();
        let (c, h, w) = (self.channels, self.height, self.width);
        let r = self.window as i64;
        let device = obs.device();
        let agent = obs.clone().slice([0..b, 0..h * w]).argmax(1);
        let (mut dys, mut dxs) = (Vec::new(), Vec::new());
        for dy in -r..=r {
            for dx in -r..=r {
                dys.push(dy);
                dxs.push(dx);
            }
        }
        let k = dys.len();
        let offsets = |v: Vec<i64>| {
            Tensor::<2, Int>::from_data(TensorData::new(v, [1, k]), &device).repeat_dim(0, b)
        };
        let y = agent.clone().div_scalar(w as i64).repeat_dim(1, k) + offsets(dys);
        let x = agent.remainder_scalar(w as i64).repeat_dim(1, k) + offsets(dxs);
        let inside = y
            .clone()
            .greater_equal_elem(0)
            .bool_and(y.clone().lower_elem(h as i64))
            .bool_and(x.clone().greater_equal_elem(0))
            .bool_and(x.clone().lower_elem(w as i64))
            .float();
        let cell = y.clamp(0, h as i64 - 1).mul_scalar(w as i64) + x.clamp(0, w as i64 - 1);
        let mut parts: Vec<Tensor<2>> = (0..c)
            .map(|ch| {
                obs.clone()
                    .gather(1, cell.clone().add_scalar((ch * h * w) as i64))
                    * inside.clone()
            })
            .collect();
        parts.push(inside);
        Tensor::cat(parts, 1)
    }

    /// burn's `Conv2d` forward of the grid CNN, the reference for
    /// [`ObservationModule::forward`]'s gathered convolutions.
    pub fn grid_convolutions_reference(&self, obs: Tensor<2>) -> Tensor<2> {
        let [b, _] = obs.dims();
        let mut x = obs.reshape([b, self.channels, self.height, self.width]);
        for conv in &self.convs2d {
            x = relu(conv.forward(x));
        }
        let [_, c, h, w] = x.dims();
        x.reshape([b, c * h * w])
    }

    /// The first convolution's FiLM `(γ, β)` `[batch, 2·c₁]` for the sequence embeddings `seq`
    /// `[batch, gru]` ([`NetConfig::grid_task_film`]); `None` without it.
    pub fn grid_task_film(&self, seq: Tensor<2>) -> Option<Tensor<2>> {
        self.task_film.as_ref().map(|film| film.forward(seq))
    }

    /// `obs`: `[batch, obs_len]`; `params`: the appended task parameters per sample, if any.
    /// A grid module with [`NetConfig::grid_task_film`] sees every task alike here (zero
    /// sequence embeddings): see [`ObservationModule::forward_with_task`].
    pub fn forward(&self, obs: Tensor<2>, params: Option<Tensor<2>>) -> Tensor<2> {
        self.forward_with_task(obs, params, None)
    }

    /// [`ObservationModule::forward`] with each sample's sequence embedding `seq` `[batch, gru]`,
    /// which a grid module's task FiLM reads (zero embeddings where `None`).
    pub fn forward_with_task(
        &self,
        obs: Tensor<2>,
        params: Option<Tensor<2>>,
        seq: Option<Tensor<2>>,
    ) -> Tensor<2> {
        let [b, _] = obs.dims();
        if let Some(mlp) = &self.mlp {
            let x = match params {
                Some(p) => Tensor::cat(vec![obs, p], 1),
                None => obs,
            };
            return mlp.forward(x);
        }
        if !self.convs1d.is_empty() {
            let n_lidar = self.bins * self.channels;
            let lidar =
                obs.clone()
                    .slice([0..b, 0..n_lidar])
                    .reshape([b, self.channels, self.bins]);
            let mut x = lidar;
            for conv in &self.convs1d {
                let len = x.dims()[2];
                // Circular padding by 2 on each side for kernel 5.
                let left = x.clone().slice([0..b, 0..x.dims()[1], len - 2..len]);
                let right = x.clone().slice([0..b, 0..x.dims()[1], 0..2]);
                x = Tensor::cat(vec![left, x, right], 2);
                x = relu(conv.forward(x));
                if let Some(pool) = &self.pool {
                    x = pool.forward(x);
                }
            }
            let [_, c, l] = x.dims();
            let flat = x.reshape([b, c * l]);
            let mut prop = obs.slice([0..b, n_lidar..n_lidar + self.proprio_len]);
            if let Some(p) = params {
                prop = Tensor::cat(vec![prop, p], 1);
            }
            let prop = match &self.proprio {
                Some(l) => relu(l.forward(prop)),
                None => prop,
            };
            let joined = Tensor::cat(vec![flat, prop], 1);
            return match &self.head {
                Some(h) => relu(h.forward(joined)),
                None => joined,
            };
        }
        let film = self.task_film.as_ref().map(|f| {
            let seq =
                seq.unwrap_or_else(|| Tensor::zeros([b, f.weight.val().dims()[0]], &obs.device()));
            f.forward(seq)
        });
        let mut parts = vec![self.grid_convolutions(obs.clone(), film)];
        if self.coordinates {
            parts.push(self.grid_centroids(obs.clone()));
        }
        if self.window > 0 {
            parts.push(self.grid_window(obs));
        }
        let flat = match parts.len() {
            1 => parts.remove(0),
            _ => Tensor::cat(parts, 1),
        };
        match params {
            Some(p) => Tensor::cat(vec![flat, p], 1),
            None => flat,
        }
    }
}
