#include "components/runtime/params.h"

#include <gtest/gtest.h>

#include <cmath>

using skinwbc::runtime::ConfigError;
using skinwbc::runtime::ParamSet;
using skinwbc::runtime::parse_graph;

namespace {

const char* kGraph = R"(<graph name="g" domain="5">
  <component name="sim" executable="skinwbc_sim">
    <param name="dt" value="0.001"/>
    <param name="mode" value="lockstep"/>
    <param name="kp" value="1, 2 3 4"/>
    <param name="flag" value="true"/>
    <param name="n" value="7"/>
  </component>
  <component name="wbo" executable="skinwbc_wbo"/>
</graph>)";

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Params, ParsesGraphComponentsAndDomain) {
  const auto g = parse_graph(kGraph, "g.xml");
  EXPECT_EQ(g.name, "g");
  EXPECT_EQ(g.domain, 5);
  ASSERT_EQ(g.components.size(), 2u);
  EXPECT_EQ(g.component("wbo").executable, "skinwbc_wbo");
  EXPECT_EQ(g.component("sim").line, 2);
}

TEST(Params, TypedValuesAndDefaults) {
  const auto g = parse_graph(kGraph, "g.xml");
  ParamSet p("g.xml", g.component("sim"));
  EXPECT_DOUBLE_EQ(p.get_double("dt", 0.01, 0.0, 1.0), 0.001);
  EXPECT_EQ(p.get_choice("mode", "x", {"lockstep", "realtime"}), "lockstep");
  EXPECT_EQ(p.get_vector("kp", {0, 0, 0, 0}, 4, 0, 10), (std::vector<double>{1, 2, 3, 4}));
  EXPECT_TRUE(p.get_bool("flag", false));
  EXPECT_EQ(p.get_int("n", 0, 0, 10), 7);
  EXPECT_DOUBLE_EQ(p.get_double("absent", 0.5, 0, 1), 0.5);
  EXPECT_NO_THROW(p.finish());
}

TEST(Params, UnknownParameterIsAnErrorWithFileLine) {
  const auto g = parse_graph(kGraph, "g.xml");
  ParamSet p("g.xml", g.component("sim"));
  p.get_double("dt", 0.01, 0.0, 1.0);
  const auto msg = error_of([&] { p.finish(); });
  EXPECT_NE(msg.find("g.xml:4:"), std::string::npos) << msg;  // 'mode' is first unread
  EXPECT_NE(msg.find("unknown parameter 'mode'"), std::string::npos) << msg;
}

TEST(Params, OutOfRangeNamesFieldExpectedAndGot) {
  const auto g = parse_graph(kGraph, "g.xml");
  ParamSet p("g.xml", g.component("sim"));
  const auto msg = error_of([&] { p.get_double("dt", 0.01, 0.01, 1.0); });
  EXPECT_NE(msg.find("g.xml:3:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("parameter 'dt'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("expected a number in [0.01, 1]"), std::string::npos) << msg;
  EXPECT_NE(msg.find("got '0.001'"), std::string::npos) << msg;
}

TEST(Params, WrongVectorLengthAndBadChoice) {
  const auto g = parse_graph(kGraph, "g.xml");
  ParamSet p("g.xml", g.component("sim"));
  EXPECT_NE(error_of([&] { p.get_vector("kp", {0, 0, 0}, 3, 0, 10); }).find("expected 3 numbers"),
            std::string::npos);
  EXPECT_NE(error_of([&] { p.get_choice("mode", "a", {"a", "b"}); }).find("one of a | b"),
            std::string::npos);
  EXPECT_NE(error_of([&] { p.require_vector("gains", 2, 0, 1); })
                .find("missing required parameter 'gains'"),
            std::string::npos);
}

TEST(Params, NonNumericAndNaNRejected) {
  const auto g = parse_graph(R"(<graph name="g"><component name="c" executable="e">
      <param name="a" value="nan"/><param name="b" value="1.5x"/></component></graph>)",
                             "n.xml");
  ParamSet p("n.xml", g.component("c"));
  EXPECT_FALSE(error_of([&] { p.get_double("a", 0, -1e9, 1e9); }).empty());
  EXPECT_FALSE(error_of([&] { p.get_double("b", 0, -1e9, 1e9); }).empty());
}

TEST(Params, MalformedXmlNamesTheLine) {
  const auto msg = error_of([] {
    parse_graph("<graph name=\"g\">\n  <component name=\"a\" executable=\"x\">\n</graph>\n", "bad.xml");
  });
  EXPECT_NE(msg.find("bad.xml:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("malformed XML"), std::string::npos) << msg;
}

TEST(Params, StructuralErrors) {
  EXPECT_NE(error_of([] { parse_graph("<nodes/>", "x.xml"); }).find("expected root element <graph>"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_graph(R"(<graph name="g"><component name="a" executable="x"/>
                             <component name="a" executable="y"/></graph>)", "x.xml");
            }).find("x.xml:2: component name 'a' is used twice"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_graph(R"(<graph name="g"><component name="a" exe="x"/></graph>)", "x.xml");
            }).find("unknown attribute 'exe'"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_graph(R"(<graph name="g" domain="999"><component name="a" executable="x"/></graph>)", "x.xml"); })
                .find("expected an integer in [0, 232], got '999'"),
            std::string::npos);
  EXPECT_NE(error_of([] { skinwbc::runtime::load_graph("/nonexistent/graph.xml"); })
                .find("cannot open graph file"),
            std::string::npos);
  const auto g = parse_graph(kGraph, "g.xml");
  EXPECT_NE(error_of([&] { g.component("nope"); }).find("no component named 'nope'"),
            std::string::npos);
}

}  // namespace
