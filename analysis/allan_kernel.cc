// Sums of squared phase differences for the overlapping Allan and Hadamard variances and
// the modified Allan variance, computed from the rate samples without storing the phase
// array. See docs/methods.md, "Computing many taus quickly".
//
// At 10^8 samples the cost is set by passes over memory and by what the working set
// costs, so averaging factors are grouped so that one pass serves many of them:
//
//  * Linear group (m <= kLinearMax): tiles of kTile points; a window of reconstructed
//    phase (phase_internal.h) in a mirrored ring covers every window x[k], x[k+m],
//    x[k+2m] of every small m and stays in L2 while the group is summed. One pass.
//  * Stride groups (large m, all multiples of a power-of-two stride s >= 256; MakePlan
//    says how they are formed): terms are visited by residue blocks [r0, r0+B) mod s,
//    walking rows k0 = j·s + r0. m = c·s pairs row j with rows j+c and j+2c, so the rows
//    of a block are rebuilt in order into a mirrored row ring where the partner of a
//    term lies exactly c·B further on, and many rows are summed like one linear tile.
//    Each row starts from the previous block's end (a carry per row) or from an anchor
//    at a multiple of 256. Rows of the original array lie s·8 bytes apart (a power of
//    two that would make them all fall into the same few cache sets); the ring is
//    contiguous. One pass per group.
//  * Any other m (an explicit τ) is summed alone with one window per stencil point.
//
// Each summing kernel is compiled for AVX-512, AVX2 and baseline x86-64 (target_clones)
// and picked at load time. Tasks are fixed by the sizes alone and partial sums are added
// in task order, so results do not depend on the executor.
#include <algorithm>
#include <atomic>
#include <bit>
#include <cstdint>
#include <cstring>
#include <memory>
#include <mutex>
#include <vector>

#include "gyrocal/analysis/allan.h"
#include "gyrocal/common/check.h"
#include "mirrored_buffer.h"
#include "phase_internal.h"

namespace gyrocal::analysis {

namespace {

using internal::kAnchorStride;
using internal::MirroredBuffer;
using internal::PhaseView;
using internal::v8d;

constexpr std::int64_t kLinearMax = std::int64_t{1} << 15;
// Terms per tile. Small tiles keep the windows of neighbouring taus (log grids) in L1;
// 1024 measured best of 1024..8192 at 10^8 (within ~10 %).
constexpr std::size_t kTile = 1024;
// A row ring of a few MB sits in L2/L3; rows of 256 points (2 KiB) keep the strided
// reads of the record efficient (measured: 1.6 vs 2.5 ns/point at 512-byte rows). A
// ring's size is set by its reach, order·m_max/s rows, and a ring in L3 costs each tau
// about twice what one in L2 does: log:N m rounded to few bits (taus.h) share large
// strides, so log:100 at 10^8 forms 16-tau groups with 1.3–1.5 MB rings (with 0.4 %
// rounding: groups of 6–15 taus with 3.5–3.9 MB rings, 35 % slower; docs/performance.md).
// A 2 MB cap measured no faster for log:100 and split the octave group into two passes.
constexpr std::size_t kRowRingBytes = 4 * 1024 * 1024;
constexpr std::size_t kRowsPerBatch = 64;  // rows summed per call in a stride group
constexpr std::size_t kMaxTasks = 64;

#define GYROCAL_KERNEL __attribute__((target_clones("avx512f", "avx2", "default")))
#define GYROCAL_INLINE __attribute__((always_inline)) inline

GYROCAL_INLINE v8d Load(const double* p) {
  v8d v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

GYROCAL_INLINE double HorizontalSum(v8d v) {
  return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
}

// Second and third differences as differences of neighbours: more accurate than
// x0 − 2x1 + x2 when the phase is large and the difference small.
template <typename V>
GYROCAL_INLINE V Diff2(V x0, V x1, V x2) {
  return (x2 - x1) - (x1 - x0);
}
template <typename V>
GYROCAL_INLINE V Diff3(V x0, V x1, V x2, V x3) {
  const V a = x1 - x0, b = x2 - x1, c = x3 - x2;
  return (c - b) - (b - a);
}

// Up to kGroup taus are summed together over the same terms: their windows share the base
// load p0, and when their lags double (octave taus) window 2m of one is window m of the
// next, so a group of four octave taus needs 6 loads per 8 terms instead of 12. Sums
// stay in vector accumulators across calls; they are reduced once per task.
constexpr int kGroup = 4;

// Per tau: 8 vector lanes (lane[8t..8t+8)) and a scalar tail. Lanes are plain doubles
// moved with unaligned loads: the alignment of v8d depends on the compile target, so a
// v8d in memory shared between clones must not be assumed 64-byte aligned.
struct Accumulators {
  explicit Accumulators(std::size_t n) : lane(8 * n, 0.0), tail(n, 0.0) {}
  std::vector<double> lane;
  std::vector<double> tail;
  double Sum(std::size_t t) const { return HorizontalSum(Load(&lane[8 * t])) + tail[t]; }
};

// For taus g < G (G <= kGroup): acc[g] += Σ_{i<len} d_g(i)², with the windows at offsets
// m_g, 2m_g (, 3m_g) given by p1[g], p2[g] (, p3[g]). kChain: p2[g] == p1[g + 1].
// The differences are formed against the shared base window, v_j = x_j − x0, and then
// D2 = v2 − 2·v1, D3 = v3 − 3·v2 + 3·v1 (an FMA where the target has one): every loaded
// window is used once, so loads fold into the subtractions and none is repeated.
template <int kOrder, int G, bool kChain>
GYROCAL_INLINE void Block(const double* p0, const double* const* p1, const double* const* p2,
                          const double* const* p3, std::size_t len, double* acc, double* tail) {
  static_assert(!kChain || kOrder == 2);
  v8d a[G];
  for (int g = 0; g < G; ++g) a[g] = Load(acc + 8 * g);
  std::size_t i = 0;
  for (; i + 8 <= len; i += 8) {
    const v8d x0 = Load(p0 + i);
    v8d v1[G];
    for (int g = 0; g < G; ++g) v1[g] = Load(p1[g] + i) - x0;
    for (int g = 0; g < G; ++g) {
      v8d d;
      if constexpr (kOrder == 2) {
        const v8d v2 = (kChain && g + 1 < G) ? v1[g + 1] : Load(p2[g] + i) - x0;
        d = v2 - 2.0 * v1[g];
      } else {
        const v8d v2 = Load(p2[g] + i) - x0;
        const v8d v3 = Load(p3[g] + i) - x0;
        d = (v3 + 3.0 * v1[g]) - 3.0 * v2;
      }
      a[g] += d * d;
    }
  }
  for (int g = 0; g < G; ++g) std::memcpy(acc + 8 * g, &a[g], sizeof a[g]);
  for (; i < len; ++i) {
    for (int g = 0; g < G; ++g) {
      const double b = p1[g][i] - p0[i];
      const double c = p2[g][i] - p0[i];
      const double d = kOrder == 2 ? c - 2.0 * b : ((p3[g][i] - p0[i]) + 3.0 * b) - 3.0 * c;
      tail[g] += d * d;
    }
  }
}

// Dispatches a group of `count` taus (1..kGroup) to the unrolled Block.
template <int kOrder>
GYROCAL_INLINE void Group(const double* p0, const double* const* p1, const double* const* p2,
                          const double* const* p3, std::size_t len, std::size_t count, bool chain,
                          double* acc, double* tail) {
  if constexpr (kOrder == 2) {
    if (chain) {
      switch (count) {
        case 4:
          return Block<2, 4, true>(p0, p1, p2, p3, len, acc, tail);
        case 3:
          return Block<2, 3, true>(p0, p1, p2, p3, len, acc, tail);
        case 2:
          return Block<2, 2, true>(p0, p1, p2, p3, len, acc, tail);
        default:
          break;
      }
    }
  }
  switch (count) {
    case 4:
      return Block<kOrder, 4, false>(p0, p1, p2, p3, len, acc, tail);
    case 3:
      return Block<kOrder, 3, false>(p0, p1, p2, p3, len, acc, tail);
    case 2:
      return Block<kOrder, 2, false>(p0, p1, p2, p3, len, acc, tail);
    default:
      return Block<kOrder, 1, false>(p0, p1, p2, p3, len, acc, tail);
  }
}

struct TauJob {
  std::size_t m;        // averaging factor
  std::size_t n_terms;  // number of differences: k < n_terms
};

// Consecutive taus summed together: [begin, begin + count), chain when lags double.
struct TauGroup {
  std::size_t begin = 0;
  std::size_t count = 0;
  bool chain = false;
};

std::vector<TauGroup> GroupTaus(const std::vector<TauJob>& jobs, int order) {
  std::vector<TauGroup> groups;
  for (std::size_t b = 0; b < jobs.size(); b += kGroup) {
    TauGroup g{b, std::min<std::size_t>(kGroup, jobs.size() - b), order == 2};
    for (std::size_t t = b + 1; t < b + g.count; ++t) {
      g.chain = g.chain && jobs[t].m == 2 * jobs[t - 1].m;
    }
    groups.push_back(g);
  }
  return groups;
}

// Sums terms [k0, k1) of every tau in `groups`; the window of tau t at offset j·m_t
// starts at ptr(t, j). Terms past a tau's n_terms are skipped.
template <int kOrder, typename Ptr>
GYROCAL_INLINE void SumGroups(const std::vector<TauGroup>& groups, const TauJob* taus,
                              std::size_t k0, std::size_t k1, const double* p0, Ptr ptr,
                              Accumulators& acc) {
  for (const TauGroup& g : groups) {
    const double* p1[kGroup];
    const double* p2[kGroup];
    const double* p3[kGroup];
    std::size_t common = k1;
    for (std::size_t i = 0; i < g.count; ++i) {
      const std::size_t t = g.begin + i;
      p1[i] = ptr(t, 1);
      p2[i] = ptr(t, 2);
      p3[i] = kOrder == 3 ? ptr(t, 3) : p2[i];
      common = std::min(common, std::max(k0, taus[t].n_terms));
    }
    if (common > k0) {
      Group<kOrder>(p0, p1, p2, p3, common - k0, g.count, g.chain, &acc.lane[8 * g.begin],
                    &acc.tail[g.begin]);
    }
    // Near the end of the record the taus of a group stop at different terms.
    for (std::size_t i = 0; i < g.count; ++i) {
      const std::size_t t = g.begin + i;
      const std::size_t end = std::min(k1, taus[t].n_terms);
      if (end > common) {
        const std::size_t o = common - k0;
        const double* q1 = p1[i] + o;
        const double* q2 = p2[i] + o;
        const double* q3 = p3[i] + o;
        Block<kOrder, 1, false>(p0 + o, &q1, &q2, &q3, end - common, &acc.lane[8 * t],
                                &acc.tail[t]);
      }
    }
  }
}

// Buffers shared by the tasks of one call, so that each worker touches fresh memory at
// most once (first touches are expensive on the project's VMs): plain scratch arrays and
// mirrored windows (mirrored_buffer.h). Thread-safe.
class BufferPool {
 public:
  BufferPool(std::size_t scratch_size, std::size_t window_size)
      : scratch_size_(scratch_size), window_size_(window_size) {}

  struct Lease {
    std::unique_ptr<double[]> scratch;
    std::unique_ptr<MirroredBuffer> window;
  };
  // A lease with a window of window_size elements (or more); window is null if the
  // mirrored mapping could not be made.
  Lease Get() {
    {
      std::lock_guard lock(mu_);
      if (!free_.empty()) {
        Lease l = std::move(free_.back());
        free_.pop_back();
        return l;
      }
    }
    Lease l;
    if (scratch_size_ > 0) l.scratch = std::make_unique_for_overwrite<double[]>(scratch_size_);
    if (window_size_ > 0) l.window = MirroredBuffer::Create(window_size_);
    return l;
  }
  void Put(Lease l) {
    std::lock_guard lock(mu_);
    free_.push_back(std::move(l));
  }

 private:
  std::size_t scratch_size_, window_size_;
  std::mutex mu_;
  std::vector<Lease> free_;
};

// ---- Linear group ----------------------------------------------------------------

// Terms [kb, ke) of every tau; `span` = order·max m. Point k lives at ring[k mod C]
// (C = ring_size >= span + kTile, the mirror period); the ring is mirrored, so every
// window of a tile is contiguous and nothing is ever copied.
template <int kOrder, typename T>
GYROCAL_INLINE void LinearTask(const PhaseView<T>& v, std::size_t kb, std::size_t ke,
                               const TauJob* taus, const std::vector<TauGroup>& groups,
                               std::size_t span, double* ring, std::size_t ring_size,
                               Accumulators& acc) {
  const std::size_t n_points = v.n + 1;
  std::size_t filled_to = kb;  // points [max(kb, filled_to − C), filled_to) are in the ring
  for (std::size_t k0 = kb; k0 < ke; k0 += kTile) {
    const std::size_t k1 = std::min(k0 + kTile, ke);
    const std::size_t need = std::min(n_points, k1 + span);
    if (need > filled_to) {
      // Refill as far as the ring allows without overwriting point k0.
      const std::size_t to = std::min({n_points, ke + span, k0 + ring_size});
      v.Fill(filled_to, to, ring + filled_to % ring_size);
      filled_to = to;
    }
    const double* base = ring + k0 % ring_size;
    SumGroups<kOrder>(
        groups, taus, k0, k1, base,
        [&](std::size_t t, std::size_t j) { return base + j * taus[t].m; }, acc);
  }
}

// ---- Stride groups -----------------------------------------------------------------

struct StrideGroup {
  std::size_t s = 0;          // stride, a multiple of 256 (banded) or m itself (single)
  std::size_t width = 0;      // residue block width B (divides 256 for banded groups)
  std::size_t ring_rows = 0;  // rows the row ring needs at least: reach + 1 + 2·batch
  bool banded = false;
  std::vector<std::size_t> taus;  // indices into the caller's m list
};

// One task of a banded stride group: residues [ra, rb), rows [j0, j1).
//
// The rows of a residue block are rebuilt, in order, into a mirrored ring of rows, so the
// terms of rows [ja, jb) form one contiguous span and the partner of a term at m = c·s
// lies exactly c·width further on: the span is summed like a linear tile with lags
// c·width.
template <int kOrder, typename T>
GYROCAL_INLINE void StrideTask(const PhaseView<T>& v, const StrideGroup& g, std::size_t ra,
                               std::size_t rb, std::size_t j0, std::size_t j1, const TauJob* taus,
                               const std::vector<TauGroup>& groups, std::size_t n_taus,
                               double* ring, std::size_t ring_rows, double* carry,
                               Accumulators& acc) {
  const std::size_t s = g.s, width = g.width;
  const std::size_t n_points = v.n + 1;
  const std::size_t rows_total = (n_points + s - 1) / s;
  std::size_t c[16];
  GYROCAL_CHECK(n_taus <= 16, "stride group too large");
  for (std::size_t t = 0; t < n_taus; ++t) c[t] = taus[t].m / s;
  const std::size_t reach = kOrder * c[n_taus - 1];  // rows ahead a term needs
  const std::size_t j_end = std::min(rows_total, j1 + reach + 1);
  TauJob rel[16];  // the taus in row-ring coordinates
  for (std::size_t r0 = ra; r0 < rb; r0 += width) {
    const bool aligned = r0 % kAnchorStride == 0;
    // Rows [from, to): rebuilt into their ring slots, or only carried (keep = false).
    auto load = [&](std::size_t from, std::size_t to, bool keep) {
      double row[kAnchorStride];
      for (std::size_t j = from; j < to; ++j) {
        const std::size_t pos = j * s + r0;
        if (pos >= n_points) continue;  // past the end of the record
        const double start = aligned ? v.anchors[pos / kAnchorStride] : carry[j - j0];
        carry[j - j0] = v.Row(pos, width, start, keep ? ring + (j % ring_rows) * width : row);
      }
    };
    // Terms exist for rows j with j·s + r0 < n_terms of the smallest m.
    const std::size_t n0 = taus[0].n_terms;
    const std::size_t walk_end = std::min(j1, n0 > r0 ? (n0 - r0 + s - 1) / s : j0);
    std::size_t loaded = j0;  // rows [.., loaded) are in the ring
    for (std::size_t ja = j0; ja < walk_end; ja += kRowsPerBatch) {
      const std::size_t jb = std::min(ja + kRowsPerBatch, walk_end);
      if (std::min(j_end, jb + reach) > loaded) {
        // As far ahead as the ring allows without overwriting row ja.
        const std::size_t to = std::min(j_end, ja + ring_rows);
        load(loaded, to, true);
        loaded = to;
      }
      // The valid terms of each tau form a prefix of the span: whole rows while
      // j·s + r0 + width <= n_terms, then part of one row.
      std::size_t span = 0;
      for (std::size_t t = 0; t < n_taus; ++t) {
        const std::size_t n_t = taus[t].n_terms;
        const std::size_t full = n_t >= r0 + width ? (n_t - r0 - width) / s + 1 : 0;
        std::size_t len = (std::min(jb, std::max(ja, full)) - ja) * width;
        if (full >= ja && full < jb && n_t > r0 + full * s) {
          len += std::min(width, n_t - r0 - full * s);
        }
        rel[t] = TauJob{c[t] * width, len};
        span = std::max(span, len);
      }
      const double* base = ring + (ja % ring_rows) * width;
      SumGroups<kOrder>(
          groups, rel, 0, span, base,
          [&](std::size_t t, std::size_t jj) { return base + jj * rel[t].m; }, acc);
    }
    // Rows the walk did not reach still carry into the next block of this chunk.
    if ((r0 + width) % kAnchorStride != 0) load(std::max(j0, loaded), j_end, false);
  }
}

// A single m with no shared stride: one window per stencil point, tile by tile.
template <int kOrder, typename T>
GYROCAL_INLINE void SingleTask(const PhaseView<T>& v, const TauJob& tau, std::size_t kb,
                               std::size_t ke, double* scratch, Accumulators& acc) {
  const std::size_t n_points = v.n + 1;
  for (std::size_t k0 = kb; k0 < ke; k0 += kTile) {
    const std::size_t len = std::min(kTile, ke - k0);
    double* w[4];
    for (int j = 0; j <= kOrder; ++j) {
      w[j] = scratch + j * kTile;
      const std::size_t a = k0 + j * tau.m;
      v.Fill(a, std::min(n_points, a + len), w[j]);
    }
    const double* q1 = w[1];
    const double* q2 = w[2];
    const double* q3 = kOrder == 3 ? w[3] : w[2];
    Block<kOrder, 1, false>(w[0], &q1, &q2, &q3, len, acc.lane.data(), acc.tail.data());
  }
}

// ---- Machine-specific entry points ----------------------------------------------------
// One clone set per (order, sample type); the templates above are inlined into each.

// Tasks<order, T>::linear/stride/single name the clones for one (order, sample type).
template <int kOrder, typename T>
struct Tasks;

#define GYROCAL_TASKS(ORDER, T, SUFFIX)                                                            \
  GYROCAL_KERNEL void LinearTask##SUFFIX(const PhaseView<T>& v, std::size_t kb, std::size_t ke,    \
                                         const TauJob* taus, const std::vector<TauGroup>& groups,  \
                                         std::size_t span, double* ring, std::size_t ring_size,    \
                                         Accumulators& acc) {                                      \
    LinearTask<ORDER>(v, kb, ke, taus, groups, span, ring, ring_size, acc);                        \
  }                                                                                                \
  GYROCAL_KERNEL void StrideTask##SUFFIX(                                                          \
      const PhaseView<T>& v, const StrideGroup& g, std::size_t ra, std::size_t rb, std::size_t j0, \
      std::size_t j1, const TauJob* taus, const std::vector<TauGroup>& groups, std::size_t n,      \
      double* ring, std::size_t ring_rows, double* carry, Accumulators& acc) {                     \
    StrideTask<ORDER>(v, g, ra, rb, j0, j1, taus, groups, n, ring, ring_rows, carry, acc);         \
  }                                                                                                \
  GYROCAL_KERNEL void SingleTask##SUFFIX(const PhaseView<T>& v, const TauJob& tau, std::size_t kb, \
                                         std::size_t ke, double* scratch, Accumulators& acc) {     \
    SingleTask<ORDER>(v, tau, kb, ke, scratch, acc);                                               \
  }                                                                                                \
  template <>                                                                                      \
  struct Tasks<ORDER, T> {                                                                         \
    static constexpr auto linear = LinearTask##SUFFIX;                                             \
    static constexpr auto stride = StrideTask##SUFFIX;                                             \
    static constexpr auto single = SingleTask##SUFFIX;                                             \
  };

GYROCAL_TASKS(2, double, 2d)
GYROCAL_TASKS(2, float, 2f)
GYROCAL_TASKS(3, double, 3d)
GYROCAL_TASKS(3, float, 3f)

// ---- Planning -----------------------------------------------------------------------

struct Plan {
  std::vector<std::size_t> linear;
  std::vector<StrideGroup> groups;
};

// Large m are grouped greedily in ascending order. A group's stride s is the largest
// power of two dividing all its m (at least 256, so rows start at anchor multiples); a
// group grows while its row ring, at full 256-point rows, fits kRowRingBytes (reach =
// order·m_max/s rows). Octave taus share one group (s = the smallest m, c = 1, 2, 4, …);
// log:N taus, rounded to multiples of 2^(⌊log2 m⌋−b) (taus.h), get groups of a few octaves.
// An m that shares no stride >= 256 with its neighbours (an explicit τ) is summed alone.
Plan MakePlan(std::span<const std::int64_t> m, int order) {
  Plan plan;
  auto lowbit = [](std::uint64_t v) { return v & (~v + 1); };
  auto rows_needed = [&](std::uint64_t m_max, std::uint64_t s) {
    return static_cast<std::size_t>(order * (m_max / s)) + 1 + 2 * kRowsPerBatch;
  };
  const std::size_t max_rows = kRowRingBytes / (kAnchorStride * sizeof(double));
  StrideGroup cur;
  auto close = [&] {
    if (cur.taus.empty()) return;
    const std::size_t c_max = static_cast<std::size_t>(m[cur.taus.back()]) / cur.s;
    cur.ring_rows = order * c_max + 1 + 2 * kRowsPerBatch;
    // Widest block (dividing 256) whose row ring fits kRowRingBytes. Wide rows matter:
    // each row is a separate strided read of the record.
    cur.width = kAnchorStride;
    while (cur.width > 8 && cur.ring_rows * cur.width * sizeof(double) > kRowRingBytes) {
      cur.width /= 2;
    }
    plan.groups.push_back(std::move(cur));
    cur = StrideGroup();
  };
  for (std::size_t i = 0; i < m.size(); ++i) {
    const auto mi = static_cast<std::uint64_t>(m[i]);
    if (m[i] <= kLinearMax) {
      plan.linear.push_back(i);
      continue;
    }
    if (lowbit(mi) < kAnchorStride) {  // no usable stride: alone
      StrideGroup single;
      single.s = static_cast<std::size_t>(mi);
      single.taus = {i};
      plan.groups.push_back(std::move(single));
      continue;
    }
    if (!cur.taus.empty()) {
      const std::uint64_t s = std::min<std::uint64_t>(cur.s, lowbit(mi));
      if (cur.taus.size() < 16 && rows_needed(mi, s) <= max_rows) {
        cur.s = s;
        cur.taus.push_back(i);
        continue;
      }
      close();
    }
    cur.banded = true;
    cur.s = lowbit(mi);
    cur.taus = {i};
  }
  close();
  return plan;
}

// ---- Driver -------------------------------------------------------------------------

template <int kOrder, typename T>
Result<std::vector<double>> StencilSums(const PhaseView<T>& v, std::span<const std::int64_t> m,
                                        Executor* executor) {
  const std::size_t n_points = v.n + 1;
  for (std::size_t i = 0; i < m.size(); ++i) {
    GYROCAL_CHECK(m[i] >= 1 && static_cast<std::size_t>(kOrder * m[i]) < n_points,
                  "averaging factor out of range for the record");
    GYROCAL_CHECK(i == 0 || m[i] > m[i - 1], "averaging factors must ascend");
  }
  std::vector<double> out(m.size(), 0.0);
  const Plan plan = MakePlan(m, kOrder);
  auto job = [&](std::size_t i) {
    const auto mi = static_cast<std::size_t>(m[i]);
    return TauJob{mi, n_points - kOrder * mi};
  };

  // Buffers are reused across tasks and groups: the linear sweep's window (L2-sized) in
  // one pool, and the stride groups' row rings (a few MB) with the row carries and the
  // windows of single taus in another. One ring size would put the linear window in L3.
  std::size_t span = 0;
  if (!plan.linear.empty()) span = kOrder * static_cast<std::size_t>(m[plan.linear.back()]);
  BufferPool linear_pool(0, plan.linear.empty() ? 0 : span + kTile);
  std::size_t window = 0;
  std::size_t scratch = 0;
  std::vector<std::size_t> row_split(plan.groups.size(), 1), res_split(plan.groups.size(), 1);
  for (std::size_t gi = 0; gi < plan.groups.size(); ++gi) {
    const StrideGroup& g = plan.groups[gi];
    if (!g.banded) {
      scratch = std::max(scratch, (kOrder + 1) * kTile);
      continue;
    }
    const std::size_t rows_total = (n_points + g.s - 1) / g.s;
    const std::size_t reach = kOrder * (static_cast<std::size_t>(m[g.taus.back()]) / g.s);
    res_split[gi] = std::min<std::size_t>(g.s / kAnchorStride, 16);
    row_split[gi] = std::clamp<std::size_t>(rows_total / (16 * (reach + 1)), 1,
                                            std::max<std::size_t>(1, 16 / res_split[gi]));
    const std::size_t rows_per_task = (rows_total + row_split[gi] - 1) / row_split[gi];
    window = std::max(window, g.ring_rows * g.width);
    scratch = std::max(scratch, rows_per_task + reach + 2);
  }
  BufferPool pool(scratch, window);
  std::atomic<bool> no_window{false};

  if (!plan.linear.empty()) {
    std::vector<TauJob> jobs;
    for (std::size_t i : plan.linear) jobs.push_back(job(i));
    const std::size_t total = jobs.front().n_terms;  // the smallest m has the most terms
    const std::size_t tiles = (total + kTile - 1) / kTile;
    const std::size_t tasks = std::clamp<std::size_t>(tiles / 16, 1, kMaxTasks);
    const std::vector<TauGroup> groups = GroupTaus(jobs, kOrder);
    std::vector<double> partial(tasks * jobs.size(), 0.0);
    ParallelFor(executor, tasks, [&](std::size_t task) {
      const std::size_t kb = tiles * task / tasks * kTile;
      const std::size_t ke = std::min(total, tiles * (task + 1) / tasks * kTile);
      BufferPool::Lease lease = linear_pool.Get();
      if (lease.window == nullptr) {
        no_window = true;
        return;
      }
      Accumulators acc(jobs.size());
      Tasks<kOrder, T>::linear(v, kb, ke, jobs.data(), groups, span, lease.window->data(),
                               lease.window->size(), acc);
      for (std::size_t t = 0; t < jobs.size(); ++t) partial[task * jobs.size() + t] = acc.Sum(t);
      linear_pool.Put(std::move(lease));
    });
    for (std::size_t task = 0; task < tasks; ++task) {
      for (std::size_t t = 0; t < jobs.size(); ++t) {
        out[plan.linear[t]] += partial[task * jobs.size() + t];
      }
    }
  }

  for (std::size_t gi = 0; gi < plan.groups.size() && !no_window; ++gi) {
    const StrideGroup& g = plan.groups[gi];
    std::vector<TauJob> jobs;
    for (std::size_t i : g.taus) jobs.push_back(job(i));
    if (!g.banded) {
      const std::size_t total = jobs[0].n_terms;
      const std::size_t tiles = (total + kTile - 1) / kTile;
      const std::size_t tasks = std::clamp<std::size_t>(tiles / 16, 1, kMaxTasks);
      std::vector<double> partial(tasks, 0.0);
      ParallelFor(executor, tasks, [&](std::size_t task) {
        const std::size_t kb = tiles * task / tasks * kTile;
        const std::size_t ke = std::min(total, tiles * (task + 1) / tasks * kTile);
        BufferPool::Lease lease = pool.Get();
        Accumulators acc(1);
        Tasks<kOrder, T>::single(v, jobs[0], kb, ke, lease.scratch.get(), acc);
        partial[task] = acc.Sum(0);
        pool.Put(std::move(lease));
      });
      for (double p : partial) out[g.taus[0]] += p;
      continue;
    }
    const std::size_t rows_total = (n_points + g.s - 1) / g.s;
    const std::size_t q = res_split[gi], r = row_split[gi];
    const std::size_t chunks = g.s / kAnchorStride;  // residue ranges split at anchors
    const std::vector<TauGroup> groups = GroupTaus(jobs, kOrder);
    std::vector<double> partial(q * r * jobs.size(), 0.0);
    ParallelFor(executor, q * r, [&](std::size_t task) {
      const std::size_t qi = task / r, ri = task % r;
      const std::size_t ra = chunks * qi / q * kAnchorStride;
      const std::size_t rb = chunks * (qi + 1) / q * kAnchorStride;
      const std::size_t j0 = rows_total * ri / r, j1 = rows_total * (ri + 1) / r;
      BufferPool::Lease lease = pool.Get();
      if (lease.window == nullptr) {
        no_window = true;
        return;
      }
      Accumulators acc(jobs.size());
      // The whole mirror period is the ring (at least ring_rows rows; width divides the
      // page-sized period).
      Tasks<kOrder, T>::stride(v, g, ra, rb, j0, j1, jobs.data(), groups, jobs.size(),
                               lease.window->data(), lease.window->size() / g.width,
                               lease.scratch.get(), acc);
      for (std::size_t t = 0; t < jobs.size(); ++t) partial[task * jobs.size() + t] = acc.Sum(t);
      pool.Put(std::move(lease));
    });
    for (std::size_t task = 0; task < q * r; ++task) {
      for (std::size_t t = 0; t < jobs.size(); ++t) {
        out[g.taus[t]] += partial[task * jobs.size() + t];
      }
    }
  }
  if (no_window) {
    return ResourceExhaustedError("cannot map the working windows of the Allan kernels");
  }
  return out;
}

// Modified Allan, for start points j in [jb, je): S_j = Σ_{i=j}^{j+m−1} D(i) and
// S_{j+1} = S_j + H(j), H the third difference. Each chunk starts its sum afresh, so
// rounding cannot drift over the record.
template <typename T>
double ModifiedChunk(const PhaseView<T>& v, std::size_t m, std::size_t jb, std::size_t je,
                     double* scratch) {
  const std::size_t n_points = v.n + 1;
  double* w[4];
  for (int i = 0; i < 4; ++i) w[i] = scratch + i * kTile;
  double s = 0;
  for (std::size_t i0 = jb; i0 < jb + m; i0 += kTile) {
    const std::size_t len = std::min(kTile, jb + m - i0);
    for (int k = 0; k < 3; ++k) v.Fill(i0 + k * m, i0 + k * m + len, w[k]);
    for (std::size_t i = 0; i < len; ++i) s += Diff2(w[0][i], w[1][i], w[2][i]);
  }
  const std::size_t j_last = n_points - 3 * m;  // the last start point, inclusive
  double acc = 0;
  for (std::size_t j0 = jb; j0 < je; j0 += kTile) {
    const std::size_t len = std::min(kTile, je - j0);
    // H(j) for j < j_last uses X up to j + 3m <= n_points − 1.
    const std::size_t hlen = std::min(len, j_last > j0 ? j_last - j0 : 0);
    for (int k = 0; k < 4; ++k) v.Fill(j0 + k * m, std::min(n_points, j0 + k * m + hlen), w[k]);
    for (std::size_t i = 0; i < len; ++i) {
      acc += s * s;
      if (i < hlen) s += Diff3(w[0][i], w[1][i], w[2][i], w[3][i]);
    }
  }
  return acc;
}

template <typename T>
Result<std::vector<double>> ModifiedSums(const PhaseView<T>& v, std::span<const std::int64_t> m,
                                         Executor* executor) {
  const std::size_t n_points = v.n + 1;
  std::vector<double> out(m.size(), 0.0);
  BufferPool pool(4 * kTile, 0);
  for (std::size_t t = 0; t < m.size(); ++t) {
    const auto mi = static_cast<std::size_t>(m[t]);
    GYROCAL_CHECK(mi >= 1 && 3 * mi <= n_points, "averaging factor out of range for MDEV");
    const std::size_t count = n_points - 3 * mi + 1;  // start points j = 0..M−3m
    const std::size_t chunk = std::max<std::size_t>(std::size_t{1} << 16, 4 * mi);
    const std::size_t tasks = (count + chunk - 1) / chunk;
    std::vector<double> partial(tasks, 0.0);
    ParallelFor(executor, tasks, [&](std::size_t task) {
      const std::size_t jb = task * chunk, je = std::min(count, jb + chunk);
      BufferPool::Lease lease = pool.Get();
      partial[task] = ModifiedChunk(v, mi, jb, je, lease.scratch.get());
      pool.Put(std::move(lease));
    });
    for (double p : partial) out[t] += p;
  }
  return out;
}

}  // namespace

Result<std::vector<double>> OverlappingAllanSums(const PhaseRecord& phase,
                                                 std::span<const std::int64_t> m,
                                                 Executor* executor) {
  return internal::VisitPhase(phase, [&](const auto& v) { return StencilSums<2>(v, m, executor); });
}

Result<std::vector<double>> OverlappingHadamardSums(const PhaseRecord& phase,
                                                    std::span<const std::int64_t> m,
                                                    Executor* executor) {
  return internal::VisitPhase(phase, [&](const auto& v) { return StencilSums<3>(v, m, executor); });
}

Result<std::vector<double>> ModifiedAllanSums(const PhaseRecord& phase,
                                              std::span<const std::int64_t> m, Executor* executor) {
  return internal::VisitPhase(phase, [&](const auto& v) { return ModifiedSums(v, m, executor); });
}

}  // namespace gyrocal::analysis
