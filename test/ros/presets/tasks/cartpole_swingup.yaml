# The preset pretrain_node.test gives the node: a and epochs differ from the defaults.
pretrain:
  a: 2.5
  epochs: 3
