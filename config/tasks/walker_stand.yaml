# Pretraining preset for walker_stand: `ntk_sac pretrain --task walker_stand` and the ROS pretraining
# node (fields a request does not give). Source: not in Table A.1: section 4.1's general choice mu = 1e-4, a = b = 1, with Table A.1's lambda.
# Every key is optional; command-line flags and request fields override it.
pretrain:
  # smoothing of the zeroth-order surrogate, Q(theta + mu U) - Q(theta) (Eq. 12)
  mu: 1e-4
  # weight of the gradient-norm term a * S * d^2 (Eq. 12; ||grad Q||^2 in Eq. 9)
  a: 1
  # weight of the cross term b * S * |d d'| (Eq. 12; |grad Q(s,a) . grad Q(s',a')| in Eq. 9)
  b: 1
  # lambda, the plain-SGD (ascent) learning rate of Algorithm 1
  lr: 1e-6
  # pretraining epochs over the experience (section 4.1: 100)
  epochs: 100
  # minibatch of (s, a, s', a') pairs per step: the paper does not give it; 1024 is our default
  # (pytorch_sac's SAC batch size)
  batch: 1024
  # U ~ N(0, I) draws averaged per step (the paper uses one)
  num_u: 1
# Pixel runs (SAC+AE; PlaNet's action repeat protocol, as SAC+AE's and CURL's scripts use it): what
# `action_repeat: 0` (the training setting's default) gives when `pixels` is true.
pixels:
  # control steps per agent step
  action_repeat: 2
