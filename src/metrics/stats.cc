#include "metrics/stats.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <stdexcept>

namespace ortholab {
namespace {

struct Named {
  const char* name;
  StatKind kind;
};
const Named kStats[] = {
    {"mean", StatKind::kMean},
    {"min", StatKind::kMin},
    {"max", StatKind::kMax},
    {"mean_abs", StatKind::kMeanAbs},
    {"max_abs", StatKind::kMaxAbs},
    {"rms", StatKind::kRms},
    {"max_abs_error", StatKind::kMaxAbsError},
    {"rms_error", StatKind::kRmsError},
    {"excursion_below", StatKind::kExcursionBelow},
    {"excursion_above", StatKind::kExcursionAbove},
    {"excursion_travel_below", StatKind::kExcursionTravelBelow},
    {"excursion_travel_above", StatKind::kExcursionTravelAbove},
    {"reversal_lag", StatKind::kReversalLag},
    {"rms_increment", StatKind::kRmsIncrement},
    {"mean_abs_second_difference", StatKind::kMeanAbsSecondDifference},
    {"energy", StatKind::kEnergy},
    {"band_crossings", StatKind::kBandCrossings},
};

const char* const kAggregates[] = {"mean", "max", "sum"};

// [begin, end) of the samples inside the window.
std::pair<size_t, size_t> Window(const std::vector<double>& t, double t0,
                                 std::optional<double> t1) {
  size_t b = std::lower_bound(t.begin(), t.end(), t0) - t.begin();
  size_t e =
      t1 ? std::upper_bound(t.begin(), t.end(), *t1) - t.begin() : t.size();
  return {b, std::max(b, e)};
}

// Reads the vectors of ComputeStat from the window's first sample `b`.
class VectorSamples : public StatSamples {
 public:
  VectorSamples(const std::vector<double>& t, const std::vector<double>& y,
                const std::vector<double>& r, size_t b)
      : t_(t), y_(y), r_(r), b_(b) {}
  void Read(size_t begin, size_t count, double* t_s, double* e,
            double* r) const override {
    for (size_t k = 0; k < count; ++k) {
      const size_t i = b_ + begin + k;
      t_s[k] = t_[i];
      e[k] = y_[i] - r_[i];
      r[k] = r_[i];
    }
  }

 private:
  const std::vector<double>& t_;
  const std::vector<double>& y_;
  const std::vector<double>& r_;
  size_t b_;
};

}  // namespace

const std::vector<std::string>& StatNames() {
  static const std::vector<std::string> kNames = [] {
    std::vector<std::string> n;
    for (const auto& s : kStats) n.push_back(s.name);
    return n;
  }();
  return kNames;
}

std::optional<StatKind> StatKindFromName(const std::string& name) {
  for (const auto& s : kStats) {
    if (name == s.name) return s.kind;
  }
  return std::nullopt;
}

bool StatNeedsReference(StatKind kind) {
  switch (kind) {
    case StatKind::kMaxAbsError:
    case StatKind::kRmsError:
    case StatKind::kExcursionBelow:
    case StatKind::kExcursionAbove:
    case StatKind::kExcursionTravelBelow:
    case StatKind::kExcursionTravelAbove:
    case StatKind::kReversalLag:
    case StatKind::kEnergy:
    case StatKind::kBandCrossings:
      return true;
    default:
      return false;
  }
}

const std::vector<std::string>& AggregateNames() {
  static const std::vector<std::string> kNames(std::begin(kAggregates),
                                               std::end(kAggregates));
  return kNames;
}

std::optional<AggregateKind> AggregateKindFromName(const std::string& name) {
  const AggregateKind kinds[] = {AggregateKind::kMean, AggregateKind::kMax,
                                 AggregateKind::kSum};
  for (size_t i = 0; i < std::size(kAggregates); ++i) {
    if (name == kAggregates[i]) return kinds[i];
  }
  return std::nullopt;
}

double CombineStats(AggregateKind kind, const std::vector<double>& values) {
  if (values.empty()) throw std::invalid_argument("no values to aggregate");
  double acc = kind == AggregateKind::kMax ? values[0] : 0.0;
  for (double v : values) {
    if (kind == AggregateKind::kMax) {
      acc = std::max(acc, v);
    } else {
      acc += v;
    }
  }
  return kind == AggregateKind::kMean ? acc / static_cast<double>(values.size())
                                      : acc;
}

std::optional<size_t> TurningPointFinder::Add(double v) {
  const size_t i = n_++;
  const double prev = prev_;
  prev_ = v;
  if (i == 0) return std::nullopt;
  const double dv = v - prev;
  const int sign = dv > 0 ? 1 : (dv < 0 ? -1 : 0);
  if (sign == 0) return std::nullopt;
  std::optional<size_t> turn;
  if (last_sign_ != 0 && sign != last_sign_) {
    // The turn happened over [flat_start_, i - 1].
    turn = (flat_start_ + i - 1) / 2;
  }
  flat_start_ = i;  // a new level starts here
  last_sign_ = sign;
  return turn;
}

StatAccumulator::StatAccumulator(StatKind kind, const StatSamples* samples)
    : kind_(kind), samples_(samples) {}

void StatAccumulator::Add(double t_s, double y, double r) {
  const size_t i = n_++;
  switch (kind_) {
    case StatKind::kMean:
      acc_ += y;
      break;
    case StatKind::kMin:  // as std::min_element: the first of equals
      if (i == 0 || y < acc_) acc_ = y;
      break;
    case StatKind::kMax:  // as std::max_element
      if (i == 0 || acc_ < y) acc_ = y;
      break;
    case StatKind::kMeanAbs:
      acc_ += std::fabs(y);
      break;
    case StatKind::kMaxAbs:
      acc_ = std::max(acc_, std::fabs(y));
      break;
    case StatKind::kRms:
      acc_ += y * y;
      break;
    case StatKind::kMaxAbsError:
      acc_ = std::max(acc_, std::fabs(y - r));
      break;
    case StatKind::kRmsError:
      acc_ += (y - r) * (y - r);
      break;
    case StatKind::kExcursionBelow:
      acc_ = std::max(acc_, r - y);
      break;
    case StatKind::kExcursionAbove:
      acc_ = std::max(acc_, y - r);
      break;
    case StatKind::kExcursionTravelBelow:
    case StatKind::kExcursionTravelAbove: {
      const double e = std::max(
          0.0, kind_ == StatKind::kExcursionTravelBelow ? r - y : y - r);
      acc_ += std::max(0.0, e - prev_y_);  // prev_y_: the last excursion
      prev_y_ = e;
      break;
    }
    case StatKind::kReversalLag:
      if (std::optional<size_t> turn = finder_.Add(r)) {
        any_turn_ = true;
        turns_[0] = turns_[1];
        turns_[1] = turns_[2];
        turns_[2] = static_cast<long>(*turn);
        // The turning point before it now has both neighbours.
        if (turns_[1] >= 0) ScoreTurn(n_);
      }
      break;
    case StatKind::kRmsIncrement:
      if (i > 0) acc_ += (y - prev_y_) * (y - prev_y_);
      prev_y_ = y;
      break;
    case StatKind::kMeanAbsSecondDifference:
      if (i > 1) acc_ += std::fabs((y - prev_y_) - (prev_y_ - prev2_y_));
      prev2_y_ = prev_y_;
      prev_y_ = y;
      break;
    case StatKind::kEnergy: {
      const double power = std::fabs(y * r);
      if (i > 0) acc_ += 0.5 * (prev_power_ + power) * (t_s - prev_t_s_);
      prev_power_ = power;
      prev_t_s_ = t_s;
      break;
    }
    case StatKind::kBandCrossings: {
      // The band is the settling band (2 % of max |r|) on the reference
      // seen so far, so that the count needs one pass.
      max_abs_r_ = std::max(max_abs_r_, std::fabs(r));
      const double band = kCrossingBandFraction * max_abs_r_;
      const double e = y - r;
      const int side = e > band ? 1 : (e < -band ? -1 : 0);
      if (side != 0) {
        if (side_ != 0 && side != side_) acc_ += 1.0;
        side_ = side;
      }
      break;
    }
  }
}

void StatAccumulator::ScoreTurn(size_t end) {
  // Around each turning point of r, the delay tau that best explains
  // y(t) = r(t - tau) in least squares, linearised: y - r = -tau r', so
  // tau = -sum (y - r) r' / sum r'^2 over the samples within a quarter of
  // the spacing to the neighbouring turning points (the extremum of y
  // itself is too flat to time). A symmetric window makes an amplitude
  // error (y = a r) orthogonal to r' and so not a lag.
  const size_t i = static_cast<size_t>(turns_[1]);
  size_t left = turns_[0] >= 0 ? i - static_cast<size_t>(turns_[0]) : 0;
  size_t right = turns_[2] >= 0 ? static_cast<size_t>(turns_[2]) - i : 0;
  size_t half = std::max(left, right) / 4;
  if (left) half = std::min(half, left / 4);
  if (right) half = std::min(half, right / 4);
  // r' by central differences needs a neighbour on each side of the
  // stretch inside the window.
  if (half < 2 || i < half + 1 || i + half + 1 >= end) return;
  // Samples i - half - 1 ... i + half + 1, read in chunks.
  constexpr size_t kChunk = 1024;
  double t[kChunk + 2], e[kChunk + 2], r[kChunk + 2];
  double num = 0.0, den = 0.0;
  for (size_t j0 = i - half; j0 <= i + half; j0 += kChunk) {
    const size_t j1 = std::min(j0 + kChunk, i + half + 1);  // one past
    samples_->Read(j0 - 1, j1 - j0 + 2, t, e, r);
    for (size_t j = j0; j < j1; ++j) {
      const size_t k = j - j0 + 1;
      double rd = (r[k + 1] - r[k - 1]) / (t[k + 1] - t[k - 1]);
      num += e[k] * rd;
      den += rd * rd;
    }
  }
  if (den <= 0) return;
  lag_sum_ += -num / den;
  ++used_;
}

double StatAccumulator::Result() {
  if (n_ == 0) throw std::invalid_argument("no samples in the window");
  const double n = static_cast<double>(n_);
  switch (kind_) {
    case StatKind::kMean:
    case StatKind::kMeanAbs:
      return acc_ / n;
    case StatKind::kRms:
    case StatKind::kRmsError:
      return std::sqrt(acc_ / n);
    case StatKind::kMin:
    case StatKind::kMax:
    case StatKind::kMaxAbs:
    case StatKind::kMaxAbsError:
    case StatKind::kExcursionBelow:
    case StatKind::kExcursionAbove:
    case StatKind::kExcursionTravelBelow:
    case StatKind::kExcursionTravelAbove:
    case StatKind::kEnergy:
    case StatKind::kBandCrossings:
      return acc_;
    case StatKind::kRmsIncrement:
      if (n_ < 2) throw std::invalid_argument("an increment needs 2 samples");
      return std::sqrt(acc_ / (n - 1.0));
    case StatKind::kMeanAbsSecondDifference:
      if (n_ < 3) {
        throw std::invalid_argument("a second difference needs 3 samples");
      }
      return acc_ / (n - 2.0);
    case StatKind::kReversalLag:
      if (!any_turn_) {
        throw std::invalid_argument(
            "the reference has no turning point in the window");
      }
      // The last turning point has no right neighbour.
      if (turns_[2] >= 0) {
        turns_[0] = turns_[1];
        turns_[1] = turns_[2];
        turns_[2] = -1;
        ScoreTurn(n_);
      }
      if (used_ == 0) {
        throw std::invalid_argument(
            "no turning point of the reference has room for its window");
      }
      return lag_sum_ / used_;
  }
  throw std::invalid_argument("unknown statistic");
}

std::vector<double> TurningPoints(const std::vector<double>& t_s,
                                  const std::vector<double>& r, double t0_s,
                                  std::optional<double> t1_s) {
  auto [b, e] = Window(t_s, t0_s, t1_s);
  std::vector<double> out;
  TurningPointFinder finder;
  for (size_t i = b; i < e; ++i) {
    if (std::optional<size_t> turn = finder.Add(r[i])) {
      out.push_back(t_s[b + *turn]);
    }
  }
  return out;
}

double ComputeStat(StatKind kind, const std::vector<double>& t_s,
                   const std::vector<double>& y,
                   const std::vector<double>& reference, double t0_s,
                   std::optional<double> t1_s) {
  const bool needs_ref = StatNeedsReference(kind);
  if (y.size() != t_s.size() || (needs_ref && reference.size() != t_s.size())) {
    throw std::invalid_argument("signal, reference and time differ in length");
  }
  auto [b, e] = Window(t_s, t0_s, t1_s);
  if (b >= e) throw std::invalid_argument("no samples in the window");
  VectorSamples samples(t_s, y, reference, b);
  StatAccumulator acc(kind, &samples);
  for (size_t i = b; i < e; ++i) {
    acc.Add(t_s[i], y[i], needs_ref ? reference[i] : 0.0);
  }
  return acc.Result();
}

}  // namespace ortholab
