#include "ntk_sac/nn/network.h"

#include <sstream>
#include <stdexcept>
#include <utility>

#include "ntk_sac/nn/mlp.h"

namespace ntk_sac::nn {

template <typename T>
Network<T>::Network(const Network& other) {
  *this = other;
}

template <typename T>
Network<T>& Network<T>::operator=(const Network& other) {
  if (this == &other) return *this;
  std::vector<std::unique_ptr<Layer<T>>> layers;
  for (const auto& layer : other.layers_) layers.push_back(layer->clone());
  Network copy;
  copy.add(std::move(layers), other.names_);
  copy.parameters() = other.parameters();
  return *this = std::move(copy);
}

template <typename T>
void Network<T>::add(std::unique_ptr<Layer<T>> layer, std::string name) {
  std::vector<std::unique_ptr<Layer<T>>> layers;
  layers.push_back(std::move(layer));
  add(std::move(layers), {std::move(name)});
}

template <typename T>
void Network<T>::add(std::vector<std::unique_ptr<Layer<T>>> layers,
                     std::vector<std::string> names) {
  names.resize(layers.size());
  int features = out_features();
  std::size_t size = size_;
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const Layer<T>& layer = *layers[i];
    if ((!layers_.empty() || i > 0) && layer.in_features() != features)
      throw std::invalid_argument("Network::add: layer " + layer.type() + " takes " +
                                  std::to_string(layer.in_features()) +
                                  " features, previous gives " + std::to_string(features));
    features = layer.out_features();
    size += layer.num_parameters();
    if (names[i].empty()) names[i] = std::to_string(layers_.size() + i);
  }
  // Everything that can throw comes first, so that a failure leaves the network as it was.
  Vector<T> params = Vector<T>::Zero(Eigen::Index(size));
  Vector<T> grads = Vector<T>::Zero(Eigen::Index(size));
  params.head(Eigen::Index(size_)) = parameters();
  const std::size_t count = layers_.size() + layers.size();
  layers_.reserve(count);
  names_.reserve(count);
  acts_.reserve(count + 1);
  grads_acts_.reserve(count + 1);
  row_grads_.reserve(count + 1);
  for (std::size_t i = 0; i < layers.size(); ++i) {
    layers_.push_back(std::move(layers[i]));
    names_.push_back(std::move(names[i]));
  }
  size_ = size;
  own_params_.swap(params);
  own_grads_.swap(grads);
  params_ = own_params_.data();
  grads_ = own_grads_.data();
  rebind_layers();
  acts_.resize(count + 1);
  grads_acts_.resize(count + 1);
  row_grads_.resize(count + 1);
}

template <typename T>
void Network<T>::bind(T* params, T* grads) {
  VectorMap<T>(params, size_) = parameters();
  VectorMap<T>(grads, size_).setZero();
  params_ = params;
  grads_ = grads;
  own_params_.resize(0);
  own_grads_.resize(0);
  rebind_layers();
}

template <typename T>
void Network<T>::rebind_layers() {
  std::size_t offset = 0;
  frozen_.clear();
  for (auto& layer : layers_) {
    layer->bind(params_ + offset, grads_ + offset);
    for (const auto& p : layer->parameter_shapes()) {
      if (p.frozen) frozen_.emplace_back(offset, p.size());
      offset += p.size();
    }
  }
}

template <typename T>
void Network<T>::initialize(Init scheme, std::mt19937_64& rng) {
  for (auto& layer : layers_) layer->initialize(scheme, rng);
}

template <typename T>
void Network<T>::check_input(const char* what, const Matrix<T>& x) const {
  // The messages are built only when thrown: a pass allocates nothing.
  if (layers_.empty()) throw std::logic_error(std::string("Network::") + what + ": no layers");
  if (x.cols() != in_features())
    throw std::invalid_argument(std::string("Network::") + what + ": input has " +
                                std::to_string(x.cols()) + " features, network takes " +
                                std::to_string(in_features()));
}

template <typename T>
const Matrix<T>& Network<T>::forward(const Matrix<T>& x) {
  check_input("forward", x);
  acts_[0] = x;
  for (std::size_t i = 0; i < layers_.size(); ++i) {
    acts_[i + 1].resize(x.rows(), layers_[i]->out_features());
    layers_[i]->forward(acts_[i], acts_[i + 1]);
  }
  output_ = layers_.size();
  inferred_ = false;
  return acts_.back();
}

template <typename T>
const Matrix<T>& Network<T>::infer(const Matrix<T>& x) {
  check_input("infer", x);
  inferred_ = true;
  const Matrix<T>* in = &x;
  for (std::size_t i = 0; i < layers_.size(); ++i) {
    if (layers_[i]->elementwise() && in != &x) {
      layers_[i]->forward(acts_[output_], acts_[output_]);
      continue;
    }
    acts_[i + 1].resize(x.rows(), layers_[i]->out_features());
    layers_[i]->forward(*in, acts_[i + 1]);
    in = &acts_[i + 1];
    output_ = i + 1;
  }
  return acts_[output_];
}

template <typename T>
void Network<T>::require_forward(const char* what) const {
  if (inferred_)
    throw std::logic_error(
        std::string("Network::") + what +
        ": the last pass was infer(), which keeps no activations (forward first)");
}

template <typename T>
void Network<T>::backward(const Matrix<T>& grad_output, bool param_grads, bool input_grad,
                          bool accumulate) {
  require_forward("backward");
  if (grad_output.rows() != acts_.back().rows() || grad_output.cols() != out_features())
    throw std::invalid_argument(
        "Network::backward: gradient is " + std::to_string(grad_output.rows()) + "x" +
        std::to_string(grad_output.cols()) + ", output is " + std::to_string(acts_.back().rows()) +
        "x" + std::to_string(out_features()));
  grads_acts_.back() = grad_output;
  for (int i = num_layers() - 1; i >= 0; --i) {
    Matrix<T>* grad_in = nullptr;
    if (i > 0 || input_grad) {
      grads_acts_[i].resize(acts_[i].rows(), acts_[i].cols());
      grad_in = &grads_acts_[i];
    }
    layers_[i]->backward(acts_[i], acts_[i + 1], grads_acts_[i + 1], grad_in, param_grads,
                         accumulate);
  }
}

template <typename T>
ConstRows<T> Network<T>::input_gradient_of_rows(const RowIndices& rows,
                                                const Matrix<T>& grad_output) {
  require_forward("input_gradient_of_rows");
  const auto n = Eigen::Index(rows.size()), batch = acts_.back().rows();
  if (grad_output.rows() < n || grad_output.cols() != out_features())
    throw std::invalid_argument("Network::input_gradient_of_rows: gradient is " +
                                std::to_string(grad_output.rows()) + "x" +
                                std::to_string(grad_output.cols()) + " for " + std::to_string(n) +
                                " rows of " + std::to_string(out_features()) + " outputs");
  row_seen_.assign(std::size_t(batch), false);
  for (auto r : rows) {
    if (r < 0 || r >= batch)
      throw std::out_of_range("Network::input_gradient_of_rows: row " + std::to_string(r) +
                              " of a batch of " + std::to_string(batch));
    if (row_seen_[std::size_t(r)])
      throw std::invalid_argument("Network::input_gradient_of_rows: row " + std::to_string(r) +
                                  " asked for twice");
    row_seen_[std::size_t(r)] = true;
  }
  for (int i = 0; i <= num_layers(); ++i)
    if (row_grads_[i].rows() < batch || row_grads_[i].cols() != acts_[i].cols())
      row_grads_[i].setZero(batch, acts_[i].cols());  // touched once: no page faults later
  if (n == 0) return std::as_const(row_grads_.front()).topRows(0);
  bool by_rows = true;
  for (const auto& layer : layers_) by_rows = by_rows && layer->has_backward_rows();
  if (by_rows) {
    const Matrix<T>* grad = &grad_output;
    for (int i = num_layers() - 1; i >= 0; --i) {
      layers_[i]->backward_rows(acts_[i + 1], rows, *grad, row_grads_[i]);
      grad = &row_grads_[i];
    }
  } else {  // some layer needs the whole batch: backpropagate it with zeros elsewhere
    row_grads_.back().setZero();
    row_grads_.back()(rows_of(rows), Eigen::all) = grad_output.topRows(n);
    backward(row_grads_.back(), false, true);
    row_grads_.front().topRows(n) = input_gradient()(rows_of(rows), Eigen::all);
  }
  return std::as_const(row_grads_.front()).topRows(n);
}

template <typename T>
std::vector<NamedParameter> Network<T>::named_parameters(const std::string& prefix) const {
  std::vector<NamedParameter> out;
  std::size_t offset = 0;
  for (int i = 0; i < num_layers(); ++i)
    for (const auto& p : layers_[i]->parameter_shapes()) {
      out.push_back({prefix + names_[i] + "." + p.name, p.shape, offset, p.size(), p.frozen});
      offset += p.size();
    }
  return out;
}

template <typename T>
void Network<T>::zero_frozen(Vector<T>& v) const {
  if (v.size() != Eigen::Index(size_))
    throw std::invalid_argument("Network::zero_frozen: vector has " + std::to_string(v.size()) +
                                " elements, the network " + std::to_string(size_) + " parameters");
  for (const auto& [offset, size] : frozen_)
    v.segment(Eigen::Index(offset), Eigen::Index(size)).setZero();
}

template <typename T>
std::string Network<T>::describe() const {
  std::ostringstream s;
  for (int i = 0; i < num_layers(); ++i) {
    const auto& l = *layers_[i];
    if (i) s << ' ';
    s << l.type();
    if (l.num_parameters()) s << '(' << l.in_features() << ',' << l.out_features() << ')';
  }
  return s.str();
}

template <typename T>
ParameterGroup<T>::ParameterGroup(const std::vector<Network<T>*>& networks) {
  std::size_t total = 0;
  for (auto* n : networks) total += n->num_parameters();
  params_ = Vector<T>::Zero(Eigen::Index(total));
  grads_ = Vector<T>::Zero(Eigen::Index(total));
  std::size_t offset = 0;
  for (auto* n : networks) {
    n->bind(params_.data() + offset, grads_.data() + offset);
    offset += n->num_parameters();
  }
}

template class Network<float>;
template class Network<double>;
template class ParameterGroup<float>;
template class ParameterGroup<double>;

}  // namespace ntk_sac::nn
