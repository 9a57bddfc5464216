// Test-only: the turntable capabilities the tests and benchmarks build their tables from.
//
// Each function returns a fresh value (no shared state; callable from any thread) whose
// identity strings (vendor, model, serial, firmware) are empty: a test that reads them
// back or matches them in a message sets its own. Units as in hardware::AxisLimits
// (deg, deg/s, deg/s², Hz, s).
#pragma once

#include "gyrocal/hardware/turntable.h"

namespace gyrocal::hardware::testing {

// A continuous axis limited only in rate and acceleration (no sine, no shock).
inline AxisLimits RateAxis(double max_rate_dps, double max_accel_dps2) {
  AxisLimits a;
  a.max_rate_dps = max_rate_dps;
  a.max_accel_dps2 = max_accel_dps2;
  return a;
}

// A single-axis rate table: position and rate modes on one RateAxis.
inline Capabilities RateTable(double max_rate_dps, double max_accel_dps2) {
  Capabilities c;
  c.mode_support = kSupportsPosition | kSupportsRate;
  c.axes = {RateAxis(max_rate_dps, max_accel_dps2)};
  return c;
}

// What differs between the exciter axes of the tests; see ExciterAxis.
struct ExciterLimits {
  double max_rate_dps = 0;
  double max_accel_dps2 = 0;
  double travel_deg = 0;         // the axis turns within ±travel_deg
  double sine_max_hz = 0;        // sine from 0.5 Hz up to this
  double shock_max_width_s = 0;  // half-sine widths from 5 ms up to this
};

// A limited-travel exciter axis: sine at up to 5° amplitude, half-sine shock of up to
// 20000 deg/s² peak. The table's mode_support decides which of the modes it offers.
inline AxisLimits ExciterAxis(const ExciterLimits& l) {
  AxisLimits a = RateAxis(l.max_rate_dps, l.max_accel_dps2);
  a.continuous = false;
  a.min_angle_deg = -l.travel_deg;
  a.max_angle_deg = l.travel_deg;
  a.sine_min_hz = 0.5;
  a.sine_max_hz = l.sine_max_hz;
  a.sine_max_amplitude_deg = 5;
  a.shock_max_peak_dps2 = 20000;
  a.shock_min_width_s = 0.005;
  a.shock_max_width_s = l.shock_max_width_s;
  return a;
}

}  // namespace gyrocal::hardware::testing
