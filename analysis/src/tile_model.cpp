#include "aeroasis/analysis/tile_model.hpp"

#include <fmt/format.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string_view>
#include <system_error>
#include <utility>

#include "aeroasis/core/random.hpp"

namespace aeroasis {

// Defined in the generated EmbeddedTileModelTexts.cpp (core/embed_scenarios.cmake).
const std::vector<std::pair<std::string_view, std::string_view>>& EmbeddedTileModelTexts();

namespace {

using RowMatrixF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

constexpr int kFormatVersion = 1;
constexpr const char* kPolarity[] = {"on", "off"};
constexpr const char* kRegion[] = {"centre", "ring"};

// The grey image in [0, 1], shrunk so its longer side is `side` (area averaging; enlarged
// bilinearly when smaller).
cv::Mat WorkingImage(const Image& image, int side) {
  cv::Mat grey(image.height, image.width, CV_32F);
  const int c = image.channels;
  for (int y = 0; y < image.height; ++y) {
    float* row = grey.ptr<float>(y);
    const std::uint8_t* px = image.pixels.data() + static_cast<std::size_t>(y) * image.width * c;
    for (int x = 0; x < image.width; ++x) {
      int sum = 0;
      for (int k = 0; k < c; ++k) sum += px[x * c + k];
      row[x] = static_cast<float>(sum) / (255.0f * static_cast<float>(c));
    }
  }
  const double f = double(side) / std::max(image.width, image.height);
  const int w = std::max(1, static_cast<int>(std::lround(image.width * f)));
  const int h = std::max(1, static_cast<int>(std::lround(image.height * f)));
  if (w == image.width && h == image.height) return grey;
  cv::Mat out;
  cv::resize(grey, out, cv::Size(w, h), 0, 0, f < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

std::vector<cv::Mat> Pyramid(const Image& image, const TileModelOptions& o) {
  std::vector<cv::Mat> levels{WorkingImage(image, o.working_side_px)};
  for (int s = 1; s < o.scales; ++s) {
    cv::Mat half;
    const cv::Mat& prev = levels.back();
    cv::resize(prev, half, cv::Size(std::max(1, prev.cols / 2), std::max(1, prev.rows / 2)), 0, 0,
               cv::INTER_AREA);
    levels.push_back(std::move(half));
  }
  return levels;
}

// Smallest image side the coarsest scale needs.
int MinSide(const TileModelOptions& o) { return o.patch_px << (o.scales - 1); }

// Contrast-normalises each row of `patches` in place: (x - mean) / sqrt(var + floor).
void NormalisePatches(RowMatrixF& patches, float floor) {
  const auto d = static_cast<float>(patches.cols());
  for (Eigen::Index i = 0; i < patches.rows(); ++i) {
    auto row = patches.row(i);
    const float mean = row.sum() / d;
    row.array() -= mean;
    const float var = row.squaredNorm() / d;
    row /= std::sqrt(var + floor);
  }
}

// Patch (x, y) of `level` under dihedral transform `which`, flattened row-major.
void ReadPatch(const cv::Mat& level, int x0, int y0, int p, int which, float* out) {
  for (int v = 0; v < p; ++v) {
    for (int u = 0; u < p; ++u) {
      int a = u, b = v;  // source offsets for output (u, v)
      if (which >= 4) a = p - 1 - a;
      for (int r = 0; r < (which & 3); ++r) {
        const int t = a;
        a = p - 1 - b;
        b = t;
      }
      out[v * p + u] = level.at<float>(y0 + b, x0 + a);
    }
  }
}

}  // namespace

const ParameterTable<TileModelOptions>& TileModelOptions::Parameters() {
  static const ParameterTable<TileModelOptions> table({
      {"working_side_px", &TileModelOptions::working_side_px, ParameterRange::Closed(32, 512), "px",
       "longer side of the finest scale"},
      {"scales", &TileModelOptions::scales, ParameterRange::Closed(1, 4), "",
       "each further scale halves the image"},
      {"patch_px", &TileModelOptions::patch_px, ParameterRange::Closed(3, 15), "px",
       "patch side (odd)"},
      {"stride_px", &TileModelOptions::stride_px, ParameterRange::Closed(1, 4), "px",
       "step between patches at every scale"},
      {"filters", &TileModelOptions::filters, ParameterRange::Closed(4, 256), "",
       "learned filters"},
      {"threshold", &TileModelOptions::threshold, ParameterRange::Closed(0, 5), "whitened units",
       "activation threshold"},
      {"patch_variance_floor", &TileModelOptions::patch_variance_floor,
       ParameterRange::Closed(1e-6, 1), "(DN/255)^2", "added to a patch's variance"},
      {"whitening_epsilon", &TileModelOptions::whitening_epsilon, ParameterRange::Closed(1e-4, 10),
       "", "added to the patch covariance's eigenvalues"},
      {"centre_radius_fraction", &TileModelOptions::centre_radius_fraction,
       ParameterRange::Closed(0.1, 0.9), "", "centre pooling radius, of half the shorter side"},
      {"training_patches", &TileModelOptions::training_patches, ParameterRange::Closed(1000, 1e6),
       "", "patches sampled for k-means"},
      {"kmeans_iterations", &TileModelOptions::kmeans_iterations, ParameterRange::Closed(1, 200),
       "", "k-means iterations"},
  });
  return table;
}

Status TileModelOptions::Validate(std::string_view source) const {
  if (Status s = Parameters().Validate(*this, source); !s) return s;
  if (patch_px % 2 == 0) {
    return Fail(fmt::format("{}.patch_px: expected an odd size, got {}", source, patch_px));
  }
  if (MinSide(*this) > working_side_px) {
    return Fail(fmt::format(
        "{}.scales: the coarsest scale of a {} px working image is smaller than a {} px patch, "
        "got {}",
        source, working_side_px, patch_px, scales));
  }
  return Ok();
}

struct TileModel::Impl {
  TileModelOptions options;
  // Whitening folded into the filters: response_k = filters.col(k) . normalised_patch - offset_k.
  Eigen::MatrixXf filters;  // patch_px^2 x K
  Eigen::VectorXf offsets;  // K
  std::vector<std::string> names;

  void Name() {
    names.clear();
    for (int s = 0; s < options.scales; ++s) {
      for (int k = 0; k < options.filters; ++k) {
        for (const char* pol : kPolarity) {
          for (const char* reg : kRegion) {
            names.push_back(fmt::format("learned_s{}_f{:02}_{}_{}", s, k, pol, reg));
          }
        }
      }
    }
  }
  int Dimension() const { return options.scales * options.filters * 4; }
};

TileModel::TileModel(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
TileModel::TileModel(const TileModel& other) : impl_(std::make_unique<Impl>(*other.impl_)) {}
TileModel& TileModel::operator=(const TileModel& other) {
  if (this != &other) impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}
TileModel::TileModel(TileModel&&) noexcept = default;
TileModel& TileModel::operator=(TileModel&&) noexcept = default;
TileModel::~TileModel() = default;

const TileModelOptions& TileModel::options() const { return impl_->options; }
int TileModel::dimension() const { return impl_->Dimension(); }
const std::vector<std::string>& TileModel::OutputNames() const { return impl_->names; }
int TileModel::OutputIndex(const std::string& name) const {
  const auto it = std::find(impl_->names.begin(), impl_->names.end(), name);
  return it == impl_->names.end() ? -1 : static_cast<int>(it - impl_->names.begin());
}

Result<TileModel> TileModel::Train(const std::vector<Image>& images, const TileModelOptions& o,
                                   std::uint64_t seed) {
  if (Status s = o.Validate(); !s) return tl::unexpected(s.error());
  if (images.empty()) return Fail("TileModel::Train: no training image");
  std::vector<std::vector<cv::Mat>> pyramids;
  for (std::size_t i = 0; i < images.size(); ++i) {
    const Image& im = images[i];
    if (im.empty() || std::min(im.width, im.height) < MinSide(o)) {
      return Fail(fmt::format("TileModel::Train: image {} is {}x{}: expected at least {} px a side",
                              i, im.width, im.height, MinSide(o)));
    }
    pyramids.push_back(Pyramid(im, o));
  }
  Rng rng(seed);
  const int p = o.patch_px, d = p * p, k = o.filters;
  const auto n = static_cast<Eigen::Index>(o.training_patches);
  RowMatrixF x(n, d);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& pyr = pyramids[static_cast<std::size_t>(
        rng.UniformInt(0, static_cast<int>(pyramids.size()) - 1))];
    const cv::Mat& level = pyr[static_cast<std::size_t>(rng.UniformInt(0, o.scales - 1))];
    const int x0 = rng.UniformInt(0, level.cols - p), y0 = rng.UniformInt(0, level.rows - p);
    ReadPatch(level, x0, y0, p, rng.UniformInt(0, 7), x.row(i).data());
  }
  NormalisePatches(x, static_cast<float>(o.patch_variance_floor));
  // ZCA whitening from the patches' covariance.
  const Eigen::RowVectorXd mean = x.cast<double>().colwise().mean();
  const Eigen::MatrixXd centred = x.cast<double>().rowwise() - mean;
  const Eigen::MatrixXd cov = centred.transpose() * centred / static_cast<double>(n);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov);
  const Eigen::VectorXd inv_sqrt =
      (eig.eigenvalues().array().max(0.0) + o.whitening_epsilon).rsqrt();
  const Eigen::MatrixXd whiten =
      eig.eigenvectors() * inv_sqrt.asDiagonal() * eig.eigenvectors().transpose();
  const RowMatrixF z = (centred * whiten).cast<float>();

  // Spherical k-means (Coates & Ng): each patch goes to the filter it projects on most strongly
  // (either sign) and adds its projection-weighted self; filters stay unit length.
  RowMatrixF dict(k, d);
  for (int j = 0; j < k; ++j) {
    dict.row(j) = z.row(rng.UniformInt(0, static_cast<int>(n) - 1));
    dict.row(j) /= std::max(dict.row(j).norm(), 1e-6f);
  }
  for (int it = 0; it < o.kmeans_iterations; ++it) {
    const RowMatrixF proj = z * dict.transpose();  // n x k
    RowMatrixF next = RowMatrixF::Zero(k, d);
    std::vector<int> count(static_cast<std::size_t>(k), 0);
    for (Eigen::Index i = 0; i < n; ++i) {
      Eigen::Index best = 0;
      proj.row(i).cwiseAbs().maxCoeff(&best);
      next.row(best) += proj(i, best) * z.row(i);
      ++count[static_cast<std::size_t>(best)];
    }
    for (int j = 0; j < k; ++j) {
      if (count[static_cast<std::size_t>(j)] == 0) {  // an empty cluster restarts on a patch
        next.row(j) = z.row(rng.UniformInt(0, static_cast<int>(n) - 1));
      }
      dict.row(j) = next.row(j) / std::max(next.row(j).norm(), 1e-6f);
    }
  }
  auto impl = std::make_unique<Impl>();
  impl->options = o;
  impl->filters = (whiten.cast<float>() * dict.transpose());  // d x k (whiten is symmetric)
  impl->offsets = (mean.cast<float>() * impl->filters).transpose();
  impl->Name();
  return TileModel(std::move(impl));
}

Result<std::vector<double>> TileModel::Embed(const Image& image) const {
  const TileModelOptions& o = impl_->options;
  if (image.empty() || image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != static_cast<std::size_t>(image.width) * image.height *
                                 static_cast<std::size_t>(image.channels)) {
    return Fail("TileModel::Embed: empty or malformed image");
  }
  const double f = double(o.working_side_px) / std::max(image.width, image.height);
  if (std::min(image.width, image.height) * f < MinSide(o)) {
    return Fail(
        fmt::format("TileModel::Embed: a {}x{} image is too narrow for the model's {} "
                    "scales of {} px patches",
                    image.width, image.height, o.scales, o.patch_px));
  }
  const std::vector<cv::Mat> levels = Pyramid(image, o);
  const int p = o.patch_px, d = p * p, k = o.filters;
  const float floor = static_cast<float>(o.patch_variance_floor);
  const Eigen::RowVectorXf filter_sums = impl_->filters.colwise().sum();
  const auto thr = static_cast<float>(o.threshold);
  std::vector<double> out(static_cast<std::size_t>(impl_->Dimension()), 0.0);
  for (int s = 0; s < o.scales; ++s) {
    const cv::Mat& level = levels[static_cast<std::size_t>(s)];
    const int st = o.stride_px;
    const int nx = (level.cols - p) / st + 1, ny = (level.rows - p) / st + 1;
    RowMatrixF x(static_cast<Eigen::Index>(nx) * ny, d);
    for (int y = 0; y < ny; ++y) {
      for (int xx = 0; xx < nx; ++xx) {
        float* dst = x.row(static_cast<Eigen::Index>(y) * nx + xx).data();
        for (int v = 0; v < p; ++v) {
          const float* src = level.ptr<float>(y * st + v) + xx * st;
          std::copy(src, src + p, dst + v * p);
        }
      }
    }
    const RowMatrixF r = x * impl_->filters;  // raw projections
    const float cx = 0.5f * static_cast<float>(level.cols - 1);
    const float cy = 0.5f * static_cast<float>(level.rows - 1);
    const float radius = static_cast<float>(o.centre_radius_fraction) * 0.5f *
                         static_cast<float>(std::min(level.cols, level.rows));
    Eigen::ArrayXXd sums = Eigen::ArrayXXd::Zero(4, k);  // (polarity, region) x filter
    double counts[2] = {0, 0};
    for (Eigen::Index i = 0; i < x.rows(); ++i) {
      const auto row = x.row(i);
      const float mean = row.sum() / static_cast<float>(d);
      const float var = std::max(0.0f, row.squaredNorm() / static_cast<float>(d) - mean * mean);
      const float inv = 1.0f / std::sqrt(var + floor);
      const int px = static_cast<int>(i % nx) * st + p / 2;
      const int py = static_cast<int>(i / nx) * st + p / 2;
      const float dx = static_cast<float>(px) - cx, dy = static_cast<float>(py) - cy;
      const int region = dx * dx + dy * dy <= radius * radius ? 0 : 1;
      counts[region] += 1;
      for (int j = 0; j < k; ++j) {
        const float resp = (r(i, j) - mean * filter_sums(j)) * inv - impl_->offsets(j);
        sums(region, j) += std::max(0.0f, resp - thr);
        sums(2 + region, j) += std::max(0.0f, -resp - thr);
      }
    }
    for (int j = 0; j < k; ++j) {
      for (int pol = 0; pol < 2; ++pol) {
        for (int reg = 0; reg < 2; ++reg) {
          const std::size_t at = static_cast<std::size_t>(((s * k + j) * 2 + pol) * 2 + reg);
          out[at] = counts[reg] > 0 ? sums(pol * 2 + reg, j) / counts[reg] : 0.0;
        }
      }
    }
  }
  return out;
}

std::string TileModel::ToText(const std::vector<std::string>& provenance) const {
  const TileModelOptions& o = impl_->options;
  std::string out =
      "# aeroasis tile model (format_version 1): a convolutional feature bank learned by "
      "spherical\n# k-means on whitened patches (analysis/include/aeroasis/analysis/"
      "tile_model.hpp).\n# filter_NN: offset, then patch_px^2 weights (row-major) of the "
      "whitened filter.\n";
  for (const std::string& line : provenance) out += "# " + line + "\n";
  out += fmt::format("format_version: {}\n", kFormatVersion);
  out += fmt::format("working_side_px: {}\nscales: {}\npatch_px: {}\nstride_px: {}\nfilters: {}\n",
                     o.working_side_px, o.scales, o.patch_px, o.stride_px, o.filters);
  out += fmt::format("threshold: {:.9g}\npatch_variance_floor: {:.9g}\n", o.threshold,
                     o.patch_variance_floor);
  out += fmt::format("centre_radius_fraction: {:.9g}\n", o.centre_radius_fraction);
  for (int j = 0; j < o.filters; ++j) {
    out += fmt::format("filter_{:02}: {:.9g}", j, impl_->offsets(j));
    for (Eigen::Index i = 0; i < impl_->filters.rows(); ++i) {
      out += fmt::format(" {:.9g}", impl_->filters(i, j));
    }
    out += "\n";
  }
  return out;
}

Result<TileModel> TileModel::Parse(const std::string& text, const std::string& source) {
  std::map<std::string, std::pair<int, std::vector<double>>> fields;  // key -> (line, values)
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos || colon == 0) {
      return Fail(fmt::format("{}: line {}: expected 'field: values', got '{}'", source, line_no,
                              line.substr(0, 60)));
    }
    const std::string key = line.substr(0, colon);
    std::istringstream values(line.substr(colon + 1));
    std::vector<double> v;
    std::string token;
    while (values >> token) {
      char* end = nullptr;
      const double x = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0' || !std::isfinite(x)) {
        return Fail(fmt::format("{}: line {}: {}: expected finite numbers, got '{}'", source,
                                line_no, key, token));
      }
      v.push_back(x);
    }
    if (!fields.emplace(key, std::make_pair(line_no, std::move(v))).second) {
      return Fail(fmt::format("{}: line {}: {}: given twice", source, line_no, key));
    }
  }
  auto scalar = [&](const std::string& key, const ParameterRange& range) -> Result<double> {
    const auto it = fields.find(key);
    if (it == fields.end()) return Fail(fmt::format("{}: {}: missing", source, key));
    const auto& [ln, v] = it->second;
    if (v.size() != 1 || !range.Contains(v[0])) {
      return Fail(
          fmt::format("{}: line {}: {}: expected one number in {}", source, ln, key, range.Text()));
    }
    return v[0];
  };
  TileModelOptions o;
  Result<double> version =
      scalar("format_version", ParameterRange::Closed(kFormatVersion, kFormatVersion));
  if (!version) return tl::unexpected(version.error());
  // The architecture's fields, in the ranges TileModelOptions declares.
  for (const Parameter<TileModelOptions>& p : TileModelOptions::Parameters().parameters()) {
    if (p.name == "whitening_epsilon" || p.name == "training_patches" ||
        p.name == "kmeans_iterations") {
      continue;  // training only: not in a model file
    }
    Result<double> v = scalar(std::string(p.name), p.range);
    if (!v) return tl::unexpected(v.error());
    if (const auto* real = std::get_if<double TileModelOptions::*>(&p.member)) {
      o.*(*real) = *v;
    } else {
      const auto* whole = std::get_if<int TileModelOptions::*>(&p.member);
      assert(whole);
      if (*v != std::floor(*v)) {
        return Fail(fmt::format("{}: {}: expected an integer", source, p.name));
      }
      o.*(*whole) = static_cast<int>(*v);
    }
  }
  if (Status s = o.Validate(); !s) return Fail(source + ": " + s.error().message);
  const int d = o.patch_px * o.patch_px;
  auto impl = std::make_unique<Impl>();
  impl->options = o;
  impl->filters.resize(d, o.filters);
  impl->offsets.resize(o.filters);
  for (int j = 0; j < o.filters; ++j) {
    const std::string key = fmt::format("filter_{:02}", j);
    const auto it = fields.find(key);
    if (it == fields.end()) return Fail(fmt::format("{}: {}: missing", source, key));
    const auto& [ln, v] = it->second;
    if (static_cast<int>(v.size()) != d + 1) {
      return Fail(
          fmt::format("{}: line {}: {}: expected {} numbers (offset and {} weights), got {}",
                      source, ln, key, d + 1, d, v.size()));
    }
    impl->offsets(j) = static_cast<float>(v[0]);
    for (int i = 0; i < d; ++i) impl->filters(i, j) = static_cast<float>(v[1 + i]);
    fields.erase(it);
  }
  for (const char* key :
       {"format_version", "working_side_px", "scales", "patch_px", "stride_px", "filters",
        "threshold", "patch_variance_floor", "centre_radius_fraction"}) {
    fields.erase(key);
  }
  if (!fields.empty()) {
    const auto& [key, lv] = *fields.begin();
    return Fail(fmt::format("{}: line {}: {}: unknown field", source, lv.first, key));
  }
  impl->Name();
  return TileModel(std::move(impl));
}

std::vector<std::string> EmbeddedTileModelNames() {
  std::vector<std::string> names;
  for (const auto& [name, text] : EmbeddedTileModelTexts()) names.emplace_back(name);
  std::sort(names.begin(), names.end());
  return names;
}

Result<TileModel> LoadTileModel(const std::string& name_or_path) {
  for (const auto& [name, text] : EmbeddedTileModelTexts()) {
    if (name == name_or_path)
      return TileModel::Parse(std::string(text), fmt::format("embedded:{}", name));
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(name_or_path, ec)) {
    std::string known;
    for (const std::string& n : EmbeddedTileModelNames()) known += (known.empty() ? "" : ", ") + n;
    return Fail(fmt::format("tile model '{}': not an embedded model ({}) nor a readable file",
                            name_or_path, known.empty() ? "none embedded" : known));
  }
  std::ifstream in(name_or_path, std::ios::binary);
  if (!in) return Fail(name_or_path + ": cannot open file");
  std::stringstream text;
  text << in.rdbuf();
  return TileModel::Parse(text.str(), name_or_path);
}

namespace {

// Clockwise by 90 degrees: the top-left pixel goes to the top-right.
Image Rotate90(const Image& in) {
  const int c = in.channels;
  Image out{in.height, in.width, c, std::vector<std::uint8_t>(in.pixels.size())};
  for (int y = 0; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) {
      const std::size_t src = (static_cast<std::size_t>(in.height - 1 - x) * in.width + y) * c;
      const std::size_t dst = (static_cast<std::size_t>(y) * out.width + x) * c;
      std::copy_n(in.pixels.begin() + static_cast<std::ptrdiff_t>(src), c,
                  out.pixels.begin() + static_cast<std::ptrdiff_t>(dst));
    }
  }
  return out;
}

Image FlipLeftRight(const Image& in) {
  const int c = in.channels;
  Image out = in;
  for (int y = 0; y < in.height; ++y) {
    for (int x = 0; x < in.width; ++x) {
      const std::size_t src = (static_cast<std::size_t>(y) * in.width + (in.width - 1 - x)) * c;
      const std::size_t dst = (static_cast<std::size_t>(y) * in.width + x) * c;
      std::copy_n(in.pixels.begin() + static_cast<std::ptrdiff_t>(src), c,
                  out.pixels.begin() + static_cast<std::ptrdiff_t>(dst));
    }
  }
  return out;
}

}  // namespace

Image DihedralTransform(const Image& image, int which) {
  assert(which >= 0 && which < 8);
  Image out = which >= 4 ? FlipLeftRight(image) : image;
  for (int r = 0; r < (which & 3); ++r) out = Rotate90(out);
  return out;
}

Image AdjustBrightnessContrast(const Image& image, double brightness_dn, double contrast) {
  Image out = image;
  for (std::uint8_t& v : out.pixels) {
    if (v == 0) continue;
    const double m = contrast * (v - 127.5) + 127.5 + brightness_dn;
    v = static_cast<std::uint8_t>(std::clamp(std::lround(m), 1L, 255L));
  }
  return out;
}

Image AugmentExample(const Image& image, std::uint64_t seed) {
  Rng rng(seed);
  const Image turned = DihedralTransform(image, rng.UniformInt(1, 7));
  return AdjustBrightnessContrast(turned, rng.Uniform(-15, 15), std::exp(rng.Uniform(-0.22, 0.22)));
}

}  // namespace aeroasis
