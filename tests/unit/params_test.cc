#include "components/runtime/params.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <string>
#include <unistd.h>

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

// The full schema: hosts, every component attribute, ports, a config file.
TEST(GraphSchema, ParsesEveryAttributePortAndConfigFile) {
  char tmpl[] = "/tmp/skinwbc_params_test_XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  std::ofstream(dir + "/balance.xml") << "<config>\n  <param name=\"poles\" value=\"1\"/>\n"
                                         "  <param name=\"dt\" value=\"0.002\"/>\n</config>\n";
  std::ofstream(dir + "/g.xml") << R"(<graph name="humanoid_stand" domain="23">
  <host name="h1" address="10.213.0.1"/>
  <component name="balance" executable="skinwbc_balance"
             rate="500" slot="balance" host="h1" strength="10"
             restart="always" max_restarts="4" config="balance.xml">
    <input topic="dynamics" type="DynamicsTerms"/>
    <input topic="push" type="PushCommand" optional="true"/>
    <output topic="balance" type="BalanceCommand"/>
    <param name="design" value="pole_placement"/>
  </component>
  <component name="wbo" executable="skinwbc_wbo" restart="on-failure">
    <input topic="balance" type="BalanceCommand"/>
    <output topic="torque_command" type="TorqueCommand" shared="true"/>
  </component>
</graph>
)";
  const auto g = skinwbc::runtime::load_graph(dir + "/g.xml");
  ASSERT_EQ(g.hosts.size(), 1u);
  EXPECT_EQ(g.hosts[0].name, "h1");
  EXPECT_EQ(g.hosts[0].address, "10.213.0.1");
  EXPECT_EQ(g.hosts[0].line, 2);
  const auto& b = g.component("balance");
  EXPECT_EQ(b.line, 3);
  EXPECT_DOUBLE_EQ(b.rate_hz, 500.0);
  EXPECT_EQ(b.slot, "balance");
  EXPECT_EQ(b.host, "h1");
  EXPECT_EQ(b.strength, 10);
  EXPECT_EQ(b.restart, skinwbc::runtime::RestartPolicy::kAlways);
  EXPECT_EQ(b.max_restarts, 4);
  EXPECT_EQ(b.config, dir + "/balance.xml");
  ASSERT_EQ(b.inputs.size(), 2u);
  EXPECT_EQ(b.inputs[0].topic, "dynamics");
  EXPECT_EQ(b.inputs[0].type, "DynamicsTerms");
  EXPECT_FALSE(b.inputs[0].optional);
  EXPECT_TRUE(b.inputs[1].optional);
  EXPECT_EQ(b.inputs[1].line, 7);
  ASSERT_EQ(b.outputs.size(), 1u);
  EXPECT_EQ(b.outputs[0].type, "BalanceCommand");
  EXPECT_FALSE(b.outputs[0].shared);
  // Its own params first, then the config file's, each with its file.
  ASSERT_EQ(b.params.size(), 3u);
  EXPECT_EQ(b.params[0].name, "design");
  EXPECT_TRUE(b.params[0].file.empty());
  EXPECT_EQ(b.params[1].name, "poles");
  EXPECT_EQ(b.params[1].file, dir + "/balance.xml");
  EXPECT_EQ(b.params[1].line, 2);
  const auto& w = g.component("wbo");
  EXPECT_EQ(w.restart, skinwbc::runtime::RestartPolicy::kOnFailure);
  EXPECT_EQ(w.max_restarts, 3);
  EXPECT_EQ(w.strength, 0);
  EXPECT_DOUBLE_EQ(w.rate_hz, 0.0);
  EXPECT_TRUE(w.outputs[0].shared);
  // A parameter of the config file found wrong names the config file.
  ParamSet p(g.file, b);
  p.get_string("design", "");
  const auto msg = error_of([&] { p.get_int("poles", 0, 5, 9); });
  EXPECT_NE(msg.find(dir + "/balance.xml:2: component 'balance', parameter 'poles': expected an integer in [5, 9], got '1'"),
            std::string::npos)
      << msg;
  ParamSet q(g.file, b);
  q.get_string("design", "");
  const auto unknown = error_of([&] { q.finish(); });
  EXPECT_NE(unknown.find(dir + "/balance.xml:2: component 'balance': unknown parameter 'poles'"), std::string::npos)
      << unknown;
  std::remove((dir + "/g.xml").c_str());
  std::remove((dir + "/balance.xml").c_str());
  rmdir(dir.c_str());
}

TEST(GraphSchema, EachFaultNamesFileLineAndExpectedVsGot) {
  auto err = [](const std::string& body) {
    return error_of([&] { parse_graph("<graph name=\"g\">\n" + body + "\n</graph>\n", "s.xml"); });
  };
  const std::string ok_ports = "<output topic=\"t\" type=\"Wrench\"/>";
  EXPECT_NE(err("<component name=\"a\" executable=\"x\" strength=\"-1\" slot=\"s\">" + ok_ports + "</component>")
                .find("s.xml:2: <component name='a'>: attribute 'strength': expected an integer in [0, 1000000], got '-1'"),
            std::string::npos);
  EXPECT_NE(err("<component name=\"a\" executable=\"x\" strength=\"5\">" + ok_ports + "</component>")
                .find("attribute 'strength' needs a slot"),
            std::string::npos);
  EXPECT_NE(err("<component name=\"a\" executable=\"x\" max_restarts=\"two\">" + ok_ports + "</component>")
                .find("attribute 'max_restarts': expected an integer"),
            std::string::npos);
  EXPECT_NE(err("<component name=\"a\" executable=\"x\">\n<output topic=\"t\" type=\"Wrench\" optional=\"true\"/></component>")
                .find("s.xml:3: <output topic='t'>: unknown attribute 'optional'"),
            std::string::npos);
  EXPECT_NE(err("<component name=\"a\" executable=\"x\">\n<input type=\"Wrench\"/></component>")
                .find("s.xml:3: <input>: missing attribute 'topic'"),
            std::string::npos);
  EXPECT_NE(err("<component name=\"a\" executable=\"x\">\n<input topic=\"t\" type=\"Wrench\"/>\n"
                "<output topic=\"t\" type=\"Wrench\"/></component>")
                .find("s.xml:4: component 'a': <output topic='t'> duplicates the <input> at line 3"),
            std::string::npos);
  EXPECT_NE(err("<host name=\"h1\"/>").find("s.xml:2: <host>: missing attribute 'address'"), std::string::npos);
  EXPECT_NE(err("<wire/>").find("s.xml:2: <graph>: unknown element <wire> (expected <component> or <host>)"),
            std::string::npos);
  // No hosts declared: any host name is the multi-host launcher's business.
  EXPECT_EQ(err("<component name=\"a\" executable=\"x\" host=\"h9\">" + ok_ports + "</component>"), "");
}

}  // namespace

// The `cpus` list, as the node pins itself by it and the launcher starts
// the node on it: numbers, comma-separated; anything else is refused.
TEST(ParseCpuList, TakesNumbersCommaSeparatedAndRefusesTheRest) {
  using skinwbc::runtime::parse_cpu_list;
  EXPECT_EQ(parse_cpu_list("1"), (std::vector<int>{1}));
  EXPECT_EQ(parse_cpu_list("0,1"), (std::vector<int>{0, 1}));
  for (const char* bad : {"any", "", "1,", ",1", "-1", "1.5", "x", "0,,1", "100000"}) {
    EXPECT_FALSE(parse_cpu_list(bad).has_value()) << "'" << bad << "'";
  }
}
