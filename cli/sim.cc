// gyrocal sim: runs every station of a lab file until SIGINT/SIGTERM (or --duration).
#include <fmt/format.h>
#include <signal.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "cli/commands.h"
#include "cli/version.h"
#include "gyrocal/hardware/dds_samples.h"
#include "gyrocal/io/writers.h"
#include "gyrocal/sim/lab_config.h"
#include "gyrocal/sim/random.h"

namespace gyrocal::cli {

namespace {

Status WriteTruth(const std::string& dir, const std::string& name, const nlohmann::json& j) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return InvalidArgumentError(fmt::format("--truth-dir {}: {}", dir, ec.message()));
  return io::WriteTextFile((std::filesystem::path(dir) / (name + ".json")).string(),
                           j.dump(2) + "\n");
}

Status Run(const SimArgs& a) {
  GYROCAL_ASSIGN_OR_RETURN(sim::LabConfig lab, sim::LoadLabConfig(a.config));
  // Block the stop signals before any thread starts, so every thread inherits the mask and
  // the main thread alone receives them (sigtimedwait below).
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  std::vector<std::unique_ptr<sim::SimStation>> stations;
  nlohmann::json index = {{"lab", lab.name},
                          {"config", a.config},
                          {"seed", a.seed},
                          {"speed", a.speed},
                          {"software", {{"name", "gyrocal"}, {"version", kVersion}}},
                          {"stations", nlohmann::json::array()}};
  for (std::size_t i = 0; i < lab.stations.size(); ++i) {
    sim::StationSpec& spec = lab.stations[i];
    spec.config.table.speed = a.speed;
    spec.config.seed = sim::DeriveSeed(a.seed, i);
    spec.config.DrawReferenceErrors();
    GYROCAL_ASSIGN_OR_RETURN(std::unique_ptr<sim::SimDut> dut,
                             sim::MakeDut(spec, spec.config.sample_rate_hz, a.seed, i));
    Result<std::unique_ptr<sim::SimStation>> st =
        sim::SimStation::Start(spec.config, std::move(dut));
    if (!st.ok()) return st.status().WithContext("station " + spec.config.id);
    const sim::SimStation& s = **st;
    std::printf("station %-16s %-18s modbus 127.0.0.1:%d  dds %s  %g Hz, %zu channels\n",
                s.id().c_str(), spec.kind.c_str(), s.modbus_port(),
                hardware::SampleTopicName(s.id())->c_str(), spec.config.sample_rate_hz,
                s.channels().size());
    nlohmann::json truth = s.Truth();
    truth["kind"] = spec.kind;
    index["stations"].push_back({{"id", s.id()},
                                 {"kind", spec.kind},
                                 {"modbus_port", s.modbus_port()},
                                 {"dds_topic", *hardware::SampleTopicName(s.id())}});
    if (!a.truth_dir.empty()) GYROCAL_RETURN_IF_ERROR(WriteTruth(a.truth_dir, s.id(), truth));
    stations.push_back(*std::move(st));
  }
  if (!a.truth_dir.empty()) GYROCAL_RETURN_IF_ERROR(WriteTruth(a.truth_dir, "lab", index));
  std::printf("gyrocal sim: ready, %zu stations at %gx real time%s\n", stations.size(), a.speed,
              a.duration_s > 0 ? "" : " (Ctrl-C stops)");
  std::fflush(stdout);

  const auto start = std::chrono::steady_clock::now();
  while (true) {
    timespec tick{0, 200'000'000};
    const int sig = sigtimedwait(&stop_signals, nullptr, &tick);
    if (sig == SIGINT || sig == SIGTERM) {
      spdlog::info("sim: signal {}, stopping", sig);
      break;
    }
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (a.duration_s > 0 && wall >= a.duration_s) break;
  }
  std::uint64_t slips = 0;
  for (auto& s : stations) slips += s->table().slips();
  if (slips > 0) {
    spdlog::warn("sim: the physics fell behind --speed {} times; simulated time slipped", slips);
  }
  stations.clear();  // each station stops its table, closes its port and flushes DDS
  std::printf("gyrocal sim: stopped\n");
  return Status();
}

}  // namespace

int RunSim(const GlobalArgs&, const SimArgs& a) { return ExitCode(Run(a)); }

}  // namespace gyrocal::cli
