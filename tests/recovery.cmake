# Seeded recovery of the IEEE 952 noise terms by AnalyzeAllan from simulated records with
# known coefficients (white rate noise, rate random walk, flicker, quantization, all at
# tactical grade), and unit handling on such a record.
gyrocal_add_test(NAME allan_recovery_test
                 SOURCES allan_recovery_test.cc allan_recovery_units_test.cc
                 LIBS gyrocal::analysis gyrocal::sim_models Boost::headers)
