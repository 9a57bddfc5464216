#include "gyrocal/hardware/file_replay.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "gyrocal/io/writers.h"

namespace gyrocal::hardware {
namespace {

std::string TempPath(const char* name) {
  return (std::filesystem::temp_directory_path() / (std::to_string(::getpid()) + "_" + name))
      .string();
}

TEST(FileReplayTest, CsvWithTimeColumnReplaysInContiguousBlocks) {
  const std::string path = TempPath("replay.csv");
  std::vector<double> t, a, b;
  for (int i = 0; i < 25; ++i) {
    t.push_back(10 + 0.002 * i);
    a.push_back(i);
    b.push_back(-i);
  }
  ASSERT_TRUE(io::WriteCsv(path, {"t", "angle", "output"}, {t, a, b}).ok());
  FileReplayOptions o;
  o.path = path;
  o.block_samples = 10;
  o.units = {"deg", "V"};
  auto r = FileReplayAcquisition::Open(o);
  ASSERT_TRUE(r.ok()) << r.status();
  BlockSequenceChecker checker;
  std::size_t rows = 0;
  for (int k = 0; k < 3; ++k) {
    Result<SampleBlock> blk = (*r)->Next(std::chrono::milliseconds(0));
    ASSERT_TRUE(blk.ok()) << blk.status();
    EXPECT_TRUE(checker.Accept(*blk).ok());
    EXPECT_NEAR(blk->dt_s, 0.002, 1e-15);
    EXPECT_NEAR(blk->t0_s, 10 + 0.002 * static_cast<double>(rows), 1e-12);
    ASSERT_EQ(blk->channels.size(), 2u);
    EXPECT_EQ(blk->channels[0], (ChannelInfo{"angle", "deg"}));
    EXPECT_EQ(blk->column(1)[0], -static_cast<double>(rows));
    rows += blk->n_samples;
  }
  EXPECT_EQ(rows, 25u);
  EXPECT_EQ((*r)->Next(std::chrono::milliseconds(0)).status().code(), StatusCode::kOutOfRange);
  std::remove(path.c_str());
}

TEST(FileReplayTest, NpyNeedsARateAndNonUniformTimeIsRefused) {
  const std::string npy = TempPath("replay.npy");
  const std::vector<double> m = {1, 2, 3, 4, 5, 6};
  ASSERT_TRUE(io::WriteNpy(npy, m, 3, 2).ok());
  FileReplayOptions o;
  o.path = npy;
  EXPECT_EQ(FileReplayAcquisition::Open(o).status().code(), StatusCode::kInvalidArgument);
  o.sample_rate_hz = 100;
  auto r = FileReplayAcquisition::Open(o);
  ASSERT_TRUE(r.ok()) << r.status();
  Result<SampleBlock> blk = (*r)->Next(std::chrono::milliseconds(0));
  ASSERT_TRUE(blk.ok());
  EXPECT_EQ(blk->channels[1].name, "c1");
  EXPECT_EQ(blk->column(1)[2], 6);
  EXPECT_DOUBLE_EQ(blk->dt_s, 0.01);
  std::remove(npy.c_str());

  const std::string csv = TempPath("jitter.csv");
  const std::vector<double> jt = {0, 0.001, 0.0025, 0.003}, jx = {1, 2, 3, 4};
  ASSERT_TRUE(io::WriteCsv(csv, {"t", "x"}, {jt, jx}).ok());
  FileReplayOptions j;
  j.path = csv;
  const Status s = FileReplayAcquisition::Open(j).status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("not uniform at row"), std::string::npos) << s;
  std::remove(csv.c_str());
}

}  // namespace
}  // namespace gyrocal::hardware
