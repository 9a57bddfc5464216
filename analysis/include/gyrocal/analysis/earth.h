// Reference inputs of static calibration: Earth rotation rate and WGS-84 normal gravity
// (docs/methods.md §9.2; constants and check values: docs/validation.md §6.1).
//
// Frames: ENU is the local-level frame East, North, Up at the site. Latitude is geodetic.
//
// Normal gravity is the gravity of the WGS-84 ellipsoid, not local gravity: anomalies of
// tens of mGal (1 mGal = 1e-5 m/s²) remain, and they go straight into an accelerometer
// scale factor (10 mGal ≈ 10 ppm). A gravimeter value should replace it at a real station.
//
// Pure; thread-safe.
#pragma once

#include <array>

#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

// WGS-84 Earth rotation rate Ω, rad/s (NIMA TR8350.2).
inline constexpr double kEarthRateRadps = 7.292115e-5;
// Ω in deg/h (15.0411 deg/h).
inline constexpr double kEarthRateDph = kEarthRateRadps * 180.0 / 3.14159265358979323846 * 3600.0;
// Standard gravity g_n (the unit "g" of g-sensitivity), m/s².
inline constexpr double kStandardGravityMps2 = 9.80665;

// WGS-84 defining and derived constants used by NormalGravityMps2 (TR8350.2 eqs. 4-1, 4-3).
inline constexpr double kWgs84EquatorialGravityMps2 = 9.7803253359;         // γ_e
inline constexpr double kWgs84SomiglianaK = 0.00193185265241;               // k
inline constexpr double kWgs84FirstEccentricitySquared = 0.00669437999014;  // e²
inline constexpr double kWgs84SemiMajorAxisM = 6378137.0;                   // a
inline constexpr double kWgs84Flattening = 1.0 / 298.257223563;             // f
inline constexpr double kWgs84GravityRatioM = 0.00344978650684;             // m = ω²a²b/GM

// Earth rate in ENU at geodetic latitude φ: [0, Ω·cos φ, Ω·sin φ], deg/h.
std::array<double, 3> EarthRateEnuDph(double latitude_deg);

// WGS-84 normal gravity magnitude at geodetic latitude φ and ellipsoidal height h, m/s²:
//   γ(φ)   = γ_e·(1 + k·sin²φ)/sqrt(1 − e²·sin²φ)                      (Somigliana)
//   γ(φ,h) = γ(φ)·[1 − (2/a)·(1 + f + m − 2f·sin²φ)·h + (3/a²)·h²]      (second order in h)
// Valid for |h| up to some tens of km. Check values: 9.78032534 (equator), 9.80619777
// (45°), 9.83218494 (pole), 9.80588922 (45°, 100 m).
double NormalGravityMps2(double latitude_deg, double height_m);

// INVALID_ARGUMENT unless latitude_deg is finite and within [−90, 90] and height_m is
// finite and within [−1e4, 1e5] m (the range where the second-order height series holds
// to better than 1e-7 relative).
Status ValidateSite(double latitude_deg, double height_m);

}  // namespace gyrocal::analysis
