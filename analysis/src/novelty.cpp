#include "aeroasis/analysis/novelty.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <numeric>

#include "aeroasis/analysis/signatures.hpp"
#include "aeroasis/perception/feature_extraction.hpp"

namespace aeroasis {

const ParameterTable<NoveltyOptions>& NoveltyOptions::Parameters() {
  static const ParameterTable<NoveltyOptions> table({
      {"components", &NoveltyOptions::components, ParameterRange::Closed(1, 1000), "",
       "principal components kept as what has been seen"},
      {"shrinkage", &NoveltyOptions::shrinkage, ParameterRange::Open(0, 1), "",
       "of the correlation matrix toward the identity"},
      {"min_observations", &NoveltyOptions::min_observations, ParameterRange::AtLeast(2), "",
       "below this many observations every vector scores 1 (new)"},
      {"top_features", &NoveltyOptions::top_features, ParameterRange::AtLeast(0), "",
       "features reported as having made a vector new"},
  });
  return table;
}

Status NoveltyOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
}

struct NoveltyModel::Impl {
  NoveltyOptions options;
  std::vector<std::string> names;
  std::vector<int> indices;
  std::int64_t count = 0;
  Eigen::VectorXd mean;
  Eigen::MatrixXd m2;  // sum of outer products of deviations (Welford)
  // Derived lazily from mean and m2.
  mutable bool dirty = true;
  mutable Eigen::VectorXd scale;
  mutable Eigen::MatrixXd basis;  // d x k, orthonormal
  mutable double expected_residual_sq = 1.0;

  Eigen::VectorXd Gather(const std::vector<double>& x) const {
    Eigen::VectorXd v(static_cast<Eigen::Index>(indices.size()));
    for (std::size_t i = 0; i < indices.size(); ++i) {
      assert(static_cast<std::size_t>(indices[i]) < x.size());
      const double value = x[static_cast<std::size_t>(indices[i])];
      v(static_cast<Eigen::Index>(i)) = std::isfinite(value) ? value : 0.0;
    }
    return v;
  }

  void Refresh() const {
    if (!dirty) return;
    dirty = false;
    const Eigen::Index d = mean.size();
    const double n = static_cast<double>(std::max<std::int64_t>(count, 1));
    Eigen::MatrixXd cov = m2 / n;
    scale.resize(d);
    for (Eigen::Index j = 0; j < d; ++j) {
      scale(j) = std::sqrt(std::max(cov(j, j), 0.0));
      if (!(scale(j) > 1e-12)) scale(j) = 1e-12;  // constant so far: any change is new
    }
    const Eigen::VectorXd inv = scale.cwiseInverse();
    Eigen::MatrixXd corr = inv.asDiagonal() * cov * inv.asDiagonal();
    const double a = options.shrinkage;
    corr = (1.0 - a) * corr + a * Eigen::MatrixXd::Identity(d, d);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(corr);
    const Eigen::Index k = std::min<Eigen::Index>(options.components, d);
    // Eigenvalues ascend: the last k columns are the principal axes.
    basis = eig.eigenvectors().rightCols(k);
    expected_residual_sq = std::max(1e-12, eig.eigenvalues().head(d - k).sum());
  }
};

NoveltyModel::NoveltyModel(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
NoveltyModel::NoveltyModel(NoveltyModel&&) noexcept = default;
NoveltyModel& NoveltyModel::operator=(NoveltyModel&&) noexcept = default;
NoveltyModel::~NoveltyModel() = default;

Result<NoveltyModel> NoveltyModel::Create(std::vector<std::string> feature_names,
                                          std::vector<int> feature_indices,
                                          const NoveltyOptions& options) {
  if (Status s = options.Validate(); !s) return tl::unexpected(s.error());
  if (feature_names.empty() || feature_names.size() != feature_indices.size()) {
    return Fail(fmt::format("NoveltyModel: {} feature names for {} indices (expected equal, > 0)",
                            feature_names.size(), feature_indices.size()));
  }
  for (const int i : feature_indices) {
    if (i < 0) return Fail(fmt::format("NoveltyModel: feature index {} is negative", i));
  }
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->names = std::move(feature_names);
  impl->indices = std::move(feature_indices);
  const auto d = static_cast<Eigen::Index>(impl->indices.size());
  impl->mean = Eigen::VectorXd::Zero(d);
  impl->m2 = Eigen::MatrixXd::Zero(d, d);
  return NoveltyModel(std::move(impl));
}

Result<NoveltyModel> NoveltyModel::ForCatalog(int channels, const NoveltyOptions& options) {
  if (channels != 1 && channels != 3) {
    return Fail(fmt::format("NoveltyModel: {} channels: expected 1 or 3", channels));
  }
  std::vector<std::string> names;
  std::vector<int> indices;
  const std::vector<FeatureInfo>& catalog = FeatureCatalog(channels);
  for (std::size_t i = 0; i < catalog.size(); ++i) {
    if (catalog[i].group == FeatureGroup::kShape) continue;
    names.push_back(catalog[i].name);
    indices.push_back(static_cast<int>(i));
  }
  return Create(std::move(names), std::move(indices), options);
}

std::int64_t NoveltyModel::observations() const { return impl_->count; }

void NoveltyModel::Observe(const std::vector<double>& features) {
  Impl& m = *impl_;
  const Eigen::VectorXd x = m.Gather(features);
  ++m.count;
  const Eigen::VectorXd delta = x - m.mean;
  m.mean += delta / static_cast<double>(m.count);
  m.m2.noalias() += delta * (x - m.mean).transpose();
  m.dirty = true;
}

NoveltyResult NoveltyModel::Score(const std::vector<double>& features) const {
  const Impl& m = *impl_;
  NoveltyResult r;
  if (m.count < m.options.min_observations) return r;
  m.Refresh();
  const Eigen::VectorXd x = m.Gather(features);
  Eigen::VectorXd z = (x - m.mean).cwiseQuotient(m.scale);
  for (Eigen::Index j = 0; j < z.size(); ++j) z(j) = std::clamp(z(j), -kMaxAbsZ, kMaxAbsZ);
  const Eigen::VectorXd residual = z - m.basis * (m.basis.transpose() * z);
  const double r2 = residual.squaredNorm();
  r.established = true;
  r.residual = std::sqrt(r2);
  r.typical_residual = std::sqrt(m.expected_residual_sq);
  r.score = 1.0 - std::exp(-0.5 * r2 / m.expected_residual_sq);
  std::vector<Eigen::Index> order(static_cast<std::size_t>(z.size()));
  std::iota(order.begin(), order.end(), 0);
  const auto top =
      std::min<std::size_t>(static_cast<std::size_t>(m.options.top_features), order.size());
  std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(top), order.end(),
                    [&residual](Eigen::Index a, Eigen::Index b) {
                      return std::abs(residual(a)) > std::abs(residual(b));
                    });
  for (std::size_t i = 0; i < top; ++i) {
    const Eigen::Index j = order[i];
    r.top.push_back({m.names[static_cast<std::size_t>(j)],
                     r2 > 0 ? residual(j) * residual(j) / r2 : 0.0, z(j)});
  }
  return r;
}

}  // namespace aeroasis
