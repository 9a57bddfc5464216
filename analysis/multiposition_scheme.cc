#include "gyrocal/analysis/multiposition_scheme.h"

#include <cmath>

#include <fmt/format.h>

#include "gyrocal/analysis/earth.h"
#include "gyrocal/analysis/units.h"
#include "gyrocal/common/check.h"

namespace gyrocal::analysis {

namespace {

using D = Direction;

// docs/methods.md §9.1, row = position − 1. Positions 9–16 are 1–8 with E↔W and N↔S swapped
// (180° about Up); they are spelled out so the table reads like the contract.
constexpr std::array<std::array<Direction, 3>, kMaxPosition> kTable = {{
    {D::kEast, D::kNorth, D::kUp},    // 1
    {D::kEast, D::kUp, D::kSouth},    // 2
    {D::kEast, D::kSouth, D::kDown},  // 3
    {D::kEast, D::kDown, D::kNorth},  // 4
    {D::kNorth, D::kEast, D::kDown},  // 5
    {D::kUp, D::kEast, D::kNorth},    // 6
    {D::kSouth, D::kEast, D::kUp},    // 7
    {D::kDown, D::kEast, D::kSouth},  // 8
    {D::kWest, D::kSouth, D::kUp},    // 9
    {D::kWest, D::kUp, D::kNorth},    // 10
    {D::kWest, D::kNorth, D::kDown},  // 11
    {D::kWest, D::kDown, D::kSouth},  // 12
    {D::kSouth, D::kWest, D::kDown},  // 13
    {D::kUp, D::kWest, D::kSouth},    // 14
    {D::kNorth, D::kWest, D::kUp},    // 15
    {D::kDown, D::kWest, D::kNorth},  // 16
}};

// ENU unit vector of a direction, turned clockwise (seen from above) by the heading.
Vec3 EnuVector(Direction d, double heading_deg) {
  const double a = heading_deg * kPi / 180.0;
  const double c = std::cos(a), s = std::sin(a);
  const Vec3 east = {c, -s, 0.0};
  const Vec3 north = {s, c, 0.0};
  switch (d) {
    case D::kEast:
      return east;
    case D::kNorth:
      return north;
    case D::kUp:
      return {0.0, 0.0, 1.0};
    case D::kSouth:
      return {-north[0], -north[1], 0.0};
    case D::kWest:
      return {-east[0], -east[1], 0.0};
    case D::kDown:
      return {0.0, 0.0, -1.0};
  }
  GYROCAL_CHECK(false, "unknown direction");
  return {};
}

void CheckPosition(int position) {
  GYROCAL_CHECK(position >= 1 && position <= kMaxPosition, "position out of range 1..16");
}

}  // namespace

int PositionCount(MultipositionScheme scheme) { return static_cast<int>(scheme); }

Result<MultipositionScheme> SchemeFromPositionCount(int n) {
  if (n == 8) return MultipositionScheme::kEightPosition;
  if (n == 16) return MultipositionScheme::kSixteenPosition;
  return InvalidArgumentError(fmt::format("scheme must be 8 or 16 positions, not {}", n));
}

const char* DirectionLetter(Direction d) {
  static constexpr const char* kLetters[] = {"E", "N", "U", "S", "W", "D"};
  return kLetters[static_cast<int>(d)];
}

std::array<Direction, 3> PositionAxes(int position) {
  CheckPosition(position);
  return kTable[position - 1];
}

Mat3 RotationEnuFromBody(int position, double heading_deg) {
  CheckPosition(position);
  Mat3 r{};
  for (int col = 0; col < 3; ++col) {
    const Vec3 v = EnuVector(kTable[position - 1][col], heading_deg);
    for (int row = 0; row < 3; ++row) r[row][col] = v[row];
  }
  return r;
}

PositionReference ReferenceAt(int position, double latitude_deg, double heading_deg,
                              double gravity_mps2) {
  const Mat3 r = RotationEnuFromBody(position, heading_deg);
  const Vec3 omega_enu = EarthRateEnuDph(latitude_deg);
  PositionReference ref;
  ref.position = position;
  for (int b = 0; b < 3; ++b) {
    // Row b of R_enu_from_bodyᵀ is column b of R: the ENU direction of body axis b.
    ref.f_body_mps2[b] = r[2][b] * gravity_mps2;
    ref.omega_body_dph[b] =
        r[0][b] * omega_enu[0] + r[1][b] * omega_enu[1] + r[2][b] * omega_enu[2];
  }
  return ref;
}

std::string PositionDescription(int position) {
  const std::array<Direction, 3> a = PositionAxes(position);
  return fmt::format("x {}, y {}, z {}", DirectionLetter(a[0]), DirectionLetter(a[1]),
                     DirectionLetter(a[2]));
}

}  // namespace gyrocal::analysis
