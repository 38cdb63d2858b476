# Pretraining preset for walker_run: `ntk_sac pretrain --task walker_run` and the ROS pretraining
# node (fields a request does not give). Source: paper Table A.1, row Walker-run (mu, a, b, lambda).
# Every key is optional; command-line flags and request fields override it.
pretrain:
  # smoothing of the zeroth-order surrogate, Q(theta + mu U) - Q(theta) (Eq. 12)
  mu: 1e-5
  # weight of the gradient-norm term a * S * d^2 (Eq. 12; ||grad Q||^2 in Eq. 9)
  a: 1
  # weight of the cross term b * S * |d d'| (Eq. 12; |grad Q(s,a) . grad Q(s',a')| in Eq. 9)
  b: 10
  # lambda, the plain-SGD (ascent) learning rate of Algorithm 1
  lr: 1e-6
  # pretraining epochs over the experience (section 4.1: 100)
  epochs: 100
  # minibatch of (s, a, s', a') pairs per step: the paper does not give it; 1024 is our default
  # (pytorch_sac's SAC batch size)
  batch: 1024
  # U ~ N(0, I) draws averaged per step (the paper uses one)
  num_u: 1
# Fourier-feature critics and actors (FFN: Yang, Ajay and Agrawal, ICLR 2022; code geyang/ffn): the
# scale FFN chose for this task with a target network; what `fourier_scale: auto` (the training
# setting's default) uses when critic_features or actor_features is lff or rff.
fourier:
  # W ~ N(0, (scale / inputs)^2) in y = sin(pi (W x + c))
  scale: 1e-3
# Pixel runs (SAC+AE; PlaNet's action repeat protocol, as SAC+AE's and CURL's scripts use it): what
# `action_repeat: 0` (the training setting's default) gives when `pixels` is true.
pixels:
  # control steps per agent step
  action_repeat: 2
