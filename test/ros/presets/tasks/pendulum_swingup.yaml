# A broken preset (a key no preset may have): pretrain_node must refuse its requests.
pretrain:
  lamda: 1
