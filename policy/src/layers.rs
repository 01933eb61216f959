//! Building blocks: orthogonally initialised linear layers and ReLU MLPs, and tensor helpers.

use burn::module::Module;
use burn::nn::{Initializer, Linear};
use burn::prelude::*;
use burn::tensor::activation::relu;
use burn::tensor::{Int, TensorData};

/// A linear layer with orthogonal weights (gain `gain`) and zero biases, as in DeepLTL's
/// PyTorch code and CleanRL.
pub fn linear(d_in: usize, d_out: usize, gain: f64, device: &Device) -> Linear {
    let weight =
        Initializer::Orthogonal { gain }.init_with([d_in, d_out], Some(d_in), Some(d_out), device);
    let bias = Initializer::Zeros.init([d_out], device);
    Linear {
        weight,
        bias: Some(bias),
    }
}

/// Linear layers with ReLU between them (and after the last one when `relu_out`).
#[derive(Module, Debug)]
pub struct Mlp {
    pub layers: Vec<Linear>,
    pub relu_out: bool,
}

impl Mlp {
    /// `sizes` = input width then each layer's output width.
    pub fn new(sizes: &[usize], relu_out: bool, gain: f64, device: &Device) -> Self {
        let layers = sizes
            .windows(2)
            .map(|w| linear(w[0], w[1], gain, device))
            .collect();
        Mlp { layers, relu_out }
    }

    pub fn out_dim(&self) -> usize {
        self.layers
            .last()
            .map(|l| l.weight.val().dims()[1])
            .unwrap_or(0)
    }

    pub fn forward<const D: usize>(&self, mut x: Tensor<D>) -> Tensor<D> {
        let n = self.layers.len();
        for (i, l) in self.layers.iter().enumerate() {
            x = l.forward(x);
            if i + 1 < n || self.relu_out {
                x = relu(x);
            }
        }
        x
    }
}

/// A float tensor from a flat vector.
pub fn floats<const D: usize>(values: Vec<f32>, shape: [usize; D], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(values, shape), device)
}

/// A 1-D integer tensor.
pub fn ints(values: Vec<i64>, device: &Device) -> Tensor<1, Int> {
    let n = values.len();
    Tensor::from_data(TensorData::new(values, [n]), device)
}

/// A tensor's values.
pub fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .unwrap_or_default()
}
