#pragma once
// FillFit: the fill weight (BalancerOptions::fillWeight) measured on the run
// itself. Every rank-frame a balancer sees is one sample of
//   draw ms = a x triangles + b x pixels + c_frame
// (RankReport: drawMs, triangles, pixels), fitted by least squares within
// each frame: a frame's samples are taken against their frame's means, so
// c_frame absorbs whatever the whole frame shares (the view, what the ranks
// spend per frame whatever they draw) and only how the ranks' draws differ
// inside a frame tells a from b. Older frames are forgotten geometrically;
// the weight is b / a, the triangles a pixel of a tile's footprint costs on
// this machine, GL and viewport. Until the samples determine it (enough of
// them, triangles and pixels not in proportion, a > 0, and b at least
// twice its standard error) the weight is the fallback. Pure code, one
// thread.

#include <loadbalance/Balancer.h>

#include <vector>

namespace loadbalance {

class FillFit {
public:
  // `forgetting`: the weight a sample keeps per later rank-frame (0 < f <= 1).
  explicit FillFit(double fallback, double forgetting = 0.99);
  // One frame's reports (reports with non-finite or negative figures, or
  // nothing drawn, are skipped; a frame with fewer than two left adds nothing).
  void add(const std::vector<RankReport>& reports);
  // b / a, within [0, kMaxWeight]; the fallback while the fit is undetermined.
  double weight() const { return weight_; }
  bool fitted() const { return fitted_; }
  double samples() const { return samples_; }
  static constexpr double kMaxWeight = 10;
  static constexpr int kMinSamples = 8;

private:
  void refit();
  double fallback_, forgetting_;
  // Sums over the rank-frames of (triangles, pixels, draw ms) less their
  // frame's means: t t, p p, t p, t y, p y, y y.
  double tt_ = 0, pp_ = 0, tp_ = 0, ty_ = 0, py_ = 0, yy_ = 0;
  double samples_ = 0; // rank-frames, forgotten
  double frames_ = 0;  // frames of two or more samples, forgotten (each spends one on its mean)
  int seen_ = 0;       // rank-frames added
  double weight_;
  bool fitted_ = false;
};

} // namespace loadbalance
