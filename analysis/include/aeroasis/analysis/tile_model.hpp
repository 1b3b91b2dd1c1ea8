#pragma once
// A learned tile model: a convolutional feature bank learned from example images without labels
// (Coates & Ng 2011, "An analysis of single-layer networks in unsupervised feature learning"),
// whose pooled responses are an embedding that signatures can name beside the hand-made features
// and novelty can measure distances in.
//
// Embedding one image: the grey image is shrunk (area averaging) so its longer side is
// `working_side_px`, and again by two for each further scale. At every stride_px-th position of
// every scale the patch_px x patch_px patch is contrast-normalised (its mean removed, divided by
// its standard deviation: brightness and contrast do not change it), whitened (ZCA, learned) and
// projected on each learned filter; a response r gives two rectified activations, on = max(0, r -
// threshold) and off = max(0, -r - threshold). Activations are averaged over two rotation-invariant
// pooling regions, the centre disc (radius `centre_radius_fraction` of the half shorter side;
// HiRISE landmarks are cropped centred) and the ring around it. The embedding has scales x filters
// x 2 polarities x 2 regions entries, named
//   learned_s<scale>_f<filter>_<on|off>_<centre|ring>     e.g. learned_s1_f07_on_centre
// (scale 0 the finest). Filters are learned by spherical k-means over whitened patches sampled
// from the training images, each patch in a random one of the eight rotations and flips, so the
// bank holds every orientation of what it learns.
//
// The model is a text file (format_version 1) with its provenance (the command and the data that
// made it) in its header comment; `embedded:<name>` models are built into the binary
// (analysis/models/*.txt).
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

// Ranges, units and descriptions: Parameters() (tile_model.cpp).
struct TileModelOptions {
  int working_side_px = 112;
  int scales = 2;
  int patch_px = 7;
  int stride_px = 2;
  int filters = 32;
  double threshold = 0.25;
  double patch_variance_floor = 0.0015;
  double whitening_epsilon = 0.1;
  double centre_radius_fraction = 0.5;
  int training_patches = 60000;
  int kmeans_iterations = 15;
  static const ParameterTable<TileModelOptions>& Parameters();
  Status Validate(std::string_view source = "tile_model") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

class TileModel {
 public:
  // Learns the feature bank from `images` (grey or colour; colour is averaged to grey), seeded.
  // Errors: invalid options, no image, an image smaller than the coarsest scale's patch.
  static Result<TileModel> Train(const std::vector<Image>& images, const TileModelOptions& options,
                                 std::uint64_t seed);
  // Parses a model file's text; every problem names the source and the field.
  static Result<TileModel> Parse(const std::string& text, const std::string& source);

  TileModel(const TileModel&);
  TileModel& operator=(const TileModel&);
  TileModel(TileModel&&) noexcept;
  TileModel& operator=(TileModel&&) noexcept;
  ~TileModel();

  // The model file's text; `provenance` lines go into its header comment.
  std::string ToText(const std::vector<std::string>& provenance) const;

  const TileModelOptions& options() const;
  int dimension() const;
  // Names of the embedding entries, in order (see the top of this header).
  const std::vector<std::string>& OutputNames() const;
  // Index of an output name, or -1.
  int OutputIndex(const std::string& name) const;

  // Embedding of one image (dimension() values, finite). Errors: an empty image or one smaller
  // than the coarsest scale's patch.
  Result<std::vector<double>> Embed(const Image& image) const;

 private:
  struct Impl;
  explicit TileModel(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Names of the embedded tile models, sorted.
std::vector<std::string> EmbeddedTileModelNames();
// The embedded model of that name (source "embedded:<name>"), or the model file at that path.
Result<TileModel> LoadTileModel(const std::string& name_or_path);

// One of the eight rotations and flips of an image (0 is the identity; 1-3 rotate clockwise by 90,
// 180, 270 degrees; 4-7 are those after a left-right flip): the label-preserving transforms of a
// map-projected orbital tile.
Image DihedralTransform(const Image& image, int which);
// Pixel values mapped by v' = contrast * (v - 127.5) + 127.5 + brightness_dn, clamped to 0..255;
// exact 0 (no-data fill) stays 0 so artefacts keep their look.
Image AdjustBrightnessContrast(const Image& image, double brightness_dn, double contrast);
// A label-preserving training copy of an example: a rotation/flip other than the identity,
// brightness +-15 DN and contrast x0.8 .. x1.25, drawn from `seed`.
Image AugmentExample(const Image& image, std::uint64_t seed);

}  // namespace aeroasis
