#include "components/tools/csv_table.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <functional>

using skinwbc::tools::read_csv;

namespace {

class CsvTable : public ::testing::Test {
 protected:
  std::string write(const std::string& text) {
    std::ofstream(path_) << text;
    return path_;
  }
  void TearDown() override { std::remove(path_.c_str()); }
  std::string error_of(const std::function<void()>& f) {
    try {
      f();
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  }
  std::string path_ = ::testing::TempDir() + "skinwbc_csv_test.csv";
};

TEST_F(CsvTable, ReadsHeaderAndNumbersAndSelectsColumns) {
  const auto t = read_csv(write("a, b ,c\n1,2,3\n\n4.5,-5e-1,6\n"));
  ASSERT_EQ(t.columns.size(), 3u);
  EXPECT_EQ(t.columns[1], "b");
  ASSERT_EQ(t.values.rows(), 2);
  EXPECT_DOUBLE_EQ(t.values(1, 1), -0.5);
  const auto m = t.select({"c", "a"});
  EXPECT_DOUBLE_EQ(m(0, 0), 3.0);
  EXPECT_DOUBLE_EQ(m(1, 1), 4.5);
}

TEST_F(CsvTable, NonNumericFieldNamesFileLineAndColumn) {
  const auto p = write("q0,fz\n1,2\n3,abc\n");
  EXPECT_NE(error_of([&] { read_csv(p); }).find(p + ":3: column 'fz': 'abc' is not a finite number"),
            std::string::npos);
  EXPECT_NE(error_of([&] { read_csv(write("q0,fz\n1,nan\n")); }).find("column 'fz'"), std::string::npos);
}

TEST_F(CsvTable, RaggedRowMissingColumnAndEmptyFile) {
  EXPECT_NE(error_of([&] { read_csv(write("a,b\n1,2\n3\n")); }).find(":3: 1 fields, expected 2"),
            std::string::npos);
  const auto t = read_csv(write("a,b\n1,2\n"));
  EXPECT_NE(error_of([&] { t.select({"a", "tau3"}); }).find("no column 'tau3' (columns: a, b)"),
            std::string::npos);
  EXPECT_NE(error_of([&] { read_csv(write("")); }).find("empty file"), std::string::npos);
  EXPECT_NE(error_of([&] { read_csv(write("a,b\n")); }).find("no data rows"), std::string::npos);
  EXPECT_NE(error_of([&] { read_csv("/nonexistent/x.csv"); }).find("cannot open"), std::string::npos);
}

}  // namespace
