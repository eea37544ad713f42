#include "metrics/trace_scorer.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace ortholab {
namespace {

bool SameReference(const ScoredReference& a, const ScoredReference& b) {
  if (a.column || b.column) return a.column == b.column;
  if (a.value.has_value() != b.value.has_value()) return false;
  // Bitwise, so -0.0 and 0.0 stay apart (their differences may not).
  return !a.value || std::memcmp(&*a.value, &*b.value, sizeof(double)) == 0;
}

}  // namespace

// A statistic's window read back from the spill: sample k of the window is
// record first_row - spill_base + k.
class TraceScorer::StatView : public StatSamples {
 public:
  StatView(const TraceScorer& scorer, const Stat& stat)
      : scorer_(scorer), stat_(stat) {}
  void Read(size_t begin, size_t count, double* t_s, double* e,
            double* r) const override {
    const SpillStore& spill = *scorer_.spill_;
    const size_t rec = spill.record_size();
    constexpr size_t kChunk = 256;
    buffer_.resize(kChunk * rec);
    size_t at = stat_.first_row - scorer_.spill_base_ + begin;
    for (size_t k = 0; k < count;) {
      const size_t n = std::min(kChunk, count - k);
      spill.Read(at, n, buffer_.data());
      for (size_t q = 0; q < n; ++q, ++k) {
        const double* x = buffer_.data() + q * rec;
        t_s[k] = x[0];
        e[k] = x[1 + stat_.e_slot];
        r[k] = x[1 + stat_.r_slot];
      }
      at += n;
    }
  }

 private:
  const TraceScorer& scorer_;
  const Stat& stat_;
  mutable std::vector<double> buffer_;
};

TraceScorer::TraceScorer(std::vector<ScoredWindow> windows,
                         std::vector<ScoredStat> stats, size_t memory_bytes)
    : memory_bytes_(memory_bytes) {
  lo_s_ = std::numeric_limits<double>::infinity();
  bool open_end = false;
  double hi = -std::numeric_limits<double>::infinity();
  auto widen = [&](double t0, const std::optional<double>& t1) {
    lo_s_ = std::min(lo_s_, t0);
    if (t1) {
      hi = std::max(hi, *t1);
    } else {
      open_end = true;
    }
  };
  windows_.reserve(windows.size());
  for (ScoredWindow& w : windows) {
    Window win;
    win.spec = w;
    try {
      win.acc.emplace(w.config);
    } catch (const std::invalid_argument& e) {
      win.config_error = e.what();
    }
    win.e_slot = SlotOf({true, w.signal, w.reference});
    widen(w.config.t0_s, w.config.t1_s);
    windows_.push_back(std::move(win));
  }
  stats_.reserve(stats.size());
  for (ScoredStat& s : stats) {
    Stat st;
    st.spec = s;
    st.needs_reference = StatNeedsReference(s.kind);
    stats_.push_back(std::move(st));
  }
  for (Stat& st : stats_) {
    const bool has_ref = st.spec.reference.column || st.spec.reference.value;
    if (st.spec.kind == StatKind::kReversalLag && has_ref) {
      st.e_slot = SlotOf({true, st.spec.signal, st.spec.reference});
      st.r_slot = SlotOf({false, 0, st.spec.reference});
      st.view = std::make_unique<StatView>(*this, st);
      widen(st.spec.t0_s, st.spec.t1_s);
    }
    if (!st.needs_reference || has_ref)
      st.acc.emplace(st.spec.kind, st.view.get());
  }
  if (!open_end) hi_s_ = hi;
  record_.assign(1 + slots_.size(), 0.0);
}

TraceScorer::~TraceScorer() = default;

size_t TraceScorer::SlotOf(const Slot& s) {
  for (size_t i = 0; i < slots_.size(); ++i) {
    const Slot& o = slots_[i];
    if (o.error == s.error && (!s.error || o.signal == s.signal) &&
        SameReference(o.reference, s.reference)) {
      return i;
    }
  }
  slots_.push_back(s);
  return slots_.size() - 1;
}

// Inline: it runs per column and row, and the call cost more than the read.
inline double TraceScorer::ReferenceOf(const ScoredReference& r,
                                       const double* row) {
  if (r.column) return row[*r.column];
  return r.value.value_or(0.0);
}

void TraceScorer::Row(const double* row) {
  const size_t i = rows_++;
  const double t = row[0];
  for (Window& w : windows_) {
    if (w.acc) {
      w.acc->Add(t, row[w.spec.signal], ReferenceOf(w.spec.reference, row));
    }
  }
  if (Inside(t, lo_s_, hi_s_)) {
    if (!spill_started_) {
      spill_started_ = true;
      spill_base_ = i;
      spill_ = std::make_unique<SpillStore>(record_.size(), memory_bytes_);
    }
    record_[0] = t;
    for (size_t k = 0; k < slots_.size(); ++k) {
      const Slot& s = slots_[k];
      const double r = ReferenceOf(s.reference, row);
      record_[1 + k] = s.error ? row[s.signal] - r : r;
    }
    spill_->Append(record_.data());
  }
  for (Stat& st : stats_) {
    if (!st.acc || !Inside(t, st.spec.t0_s, st.spec.t1_s)) continue;
    if (!st.started) {
      st.started = true;
      st.first_row = i;
    }
    st.acc->Add(t, row[st.spec.signal],
                st.needs_reference ? ReferenceOf(st.spec.reference, row) : 0.0);
  }
}

TraceScorer::Result TraceScorer::Finish() {
  Result out;
  constexpr size_t kChunk = 1024;
  std::vector<double> records;
  for (Window& w : windows_) {
    try {
      if (!w.acc) throw std::invalid_argument(w.config_error);
      MetricsAccumulator& acc = *w.acc;
      acc.EndForward();
      // The window from its last sample back, a chunk at a time.
      const size_t rec = spill_->record_size();
      records.resize(kChunk * rec);
      bool more = true;
      for (size_t end = acc.last() + 1; more && end > acc.first();) {
        const size_t begin =
            std::max(acc.first(), end > kChunk ? end - kChunk : 0);
        spill_->Read(begin - spill_base_, end - begin, records.data());
        for (size_t k = end - begin; more && k-- > 0;) {
          const double* x = records.data() + k * rec;
          more = acc.AddBackward(x[0], x[1 + w.e_slot]);
        }
        end = begin;
      }
      out.windows.push_back(acc.Result());
      out.window_errors.emplace_back();
    } catch (const std::invalid_argument& e) {
      out.windows.push_back(std::nullopt);
      out.window_errors.push_back(e.what());
    }
  }
  for (Stat& st : stats_) {
    std::optional<double> v;
    if (st.acc) {
      try {
        v = st.acc->Result();
      } catch (const std::invalid_argument&) {
      }
    }
    out.stats.push_back(v);
  }
  return out;
}

}  // namespace ortholab
