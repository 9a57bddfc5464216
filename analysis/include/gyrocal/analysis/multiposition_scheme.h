// The 8- and 16-position schemes of docs/methods.md §9.1 as data, and the reference inputs
// (specific force and Earth rate in the DUT body frame) of each position.
//
// Frames. ENU = local East, North, Up. The body frame is the fixture/table frame of the
// DUT (x, y, z). R_enu_from_body has as its columns the ENU directions of body x, y, z,
// so v_enu = R_enu_from_body·v_body and v_body = R_enu_from_bodyᵀ·v_enu.
//
// The table (heading 0; docs/methods.md §9 repeats it):
//   pos  x y z     pos  x y z
//    1   E N U      9   W S U
//    2   E U S     10   W U N
//    3   E S D     11   W N D
//    4   E D N     12   W D S
//    5   N E D     13   S W D
//    6   U E N     14   U W S
//    7   S E U     15   N W U
//    8   D E S     16   D W N
// Positions 1–8 are the 8-position scheme; 9–16 are 1–8 turned 180° about Up. Each is a
// proper rotation (right-handed body frame). A table heading A (deg, clockwise seen from
// above, i.e. from North towards East) turns every direction about Up by A: East becomes
// (cos A, −sin A, 0), North (sin A, cos A, 0).
//
// At rest an accelerometer measures the specific force, +g along Up:
//   f_body = R_enu_from_bodyᵀ·[0, 0, g];  ω_body = R_enu_from_bodyᵀ·[0, Ω cos φ, Ω sin φ].
//
// Pure; thread-safe.
#pragma once

#include <array>
#include <string>

#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

using Vec3 = std::array<double, 3>;
using Mat3 = std::array<Vec3, 3>;  // row-major: m[row][col]

// Stored with results as the number of positions: never renumber.
enum class MultipositionScheme : int {
  kEightPosition = 8,
  kSixteenPosition = 16,
};

// 8 or 16.
int PositionCount(MultipositionScheme scheme);
// INVALID_ARGUMENT unless n is 8 or 16.
Result<MultipositionScheme> SchemeFromPositionCount(int n);

inline constexpr int kMaxPosition = 16;

// Local-level direction names of the table.
enum class Direction : int { kEast, kNorth, kUp, kSouth, kWest, kDown };
// "E", "N", "U", "S", "W", "D".
const char* DirectionLetter(Direction d);

// The heading-0 directions of body x, y, z at `position` (1..16; CHECKed).
std::array<Direction, 3> PositionAxes(int position);

// R_enu_from_body of `position` (1..16; CHECKed) at table heading `heading_deg`.
Mat3 RotationEnuFromBody(int position, double heading_deg);

// Reference inputs of one position.
struct PositionReference {
  int position = 0;
  Vec3 f_body_mps2{};     // specific force in body axes, m/s²
  Vec3 omega_body_dph{};  // Earth rate in body axes, deg/h
};

// Reference inputs at `position` (1..16; CHECKed) for the site and table.
PositionReference ReferenceAt(int position, double latitude_deg, double heading_deg,
                              double gravity_mps2);

// "x E, y N, z U" for `position` at heading 0 (for messages).
std::string PositionDescription(int position);

}  // namespace gyrocal::analysis
