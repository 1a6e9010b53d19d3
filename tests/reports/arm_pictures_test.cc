// Pictures of the arm: the animation data agrees with the model's frames, the report's
// HTML page is well formed and links only files that exist, and a bad run directory is refused
// naming what is missing.
#include <fmt/core.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include "../experiments/fakes.h"
#include "../experiments/test_helpers.h"
#include "experiments/components.h"
#include "model/kinematics.h"
#include "reports/arm_pictures.h"
#include "reports/html.h"
#include "reports/report.h"
#include "reports/workflow.h"
#include "html_checker.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// One parsed part of the animation data: "# section i" or "# connector s" and its points.
struct DataPart {
  std::string kind;
  int index = 0;
  std::vector<Eigen::Vector3d> points;
};
struct DataFrame {
  std::size_t row = 0;
  double time_s = 0;
  std::vector<DataPart> parts;
};

std::vector<DataFrame> ParseArmData(const std::string& text) {
  std::vector<DataFrame> frames;
  std::stringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::stringstream ss(line);
    if (line[0] == '#') {
      std::string hash, word;
      ss >> hash >> word;
      if (word == "frame") {
        DataFrame f;
        int k;
        std::string row_word, time_word;
        ss >> k >> row_word >> f.row >> time_word >> f.time_s;
        EXPECT_EQ(k, static_cast<int>(frames.size()));
        frames.push_back(f);
      } else if (word == "section" || word == "connector") {
        EXPECT_FALSE(frames.empty()) << line;
        if (frames.empty()) continue;
        DataPart p;
        p.kind = word;
        ss >> p.index;
        frames.back().parts.push_back(p);
      }
      continue;
    }
    EXPECT_FALSE(frames.empty() || frames.back().parts.empty()) << "point outside a part: " << line;
    if (frames.empty() || frames.back().parts.empty()) continue;
    Eigen::Vector3d p;
    int code = -1;
    ss >> p.x() >> p.y() >> p.z() >> code;
    EXPECT_EQ(code, frames.back().parts.back().kind == "section" ? 0 : 1) << line;
    frames.back().parts.back().points.push_back(p);
  }
  return frames;
}

// A short real run (quasi-static on CVODE) of an arm whose base segment has two PCC sections,
// so that sections start at frames other than the base.
fs::path RealRun(const fs::path& base, bool plots) {
  fs::create_directories(base);
  std::string arm = testing::Slurp(testing::SourceDir() + "/config/arms/sopra.yaml");
  arm.replace(arm.find("sections: 1 "), 11, "sections: 2");
  testing::WriteText(base / "arm.yaml", arm);
  std::string yaml = testing::Slurp(testing::TestData("short_circle.yaml"));
  yaml.replace(yaml.find("config/arms/sopra.yaml"), 22, (base / "arm.yaml").string());
  yaml.replace(yaml.find("duration_s: 3"), 13, "duration_s: 1.5");
  yaml += "obstacles:\n  - {centre_m: [0.0, 0.1, -0.26], radius_m: 0.02}\n";
  testing::WriteText(base / "scenario.yaml", yaml);
  WorkflowOptions o;
  o.suite.quiet = true;
  o.report_options.plots = plots;
  const WorkflowResult r = RunScenarioFile((base / "scenario.yaml").string(), base / "out", o,
                                           testing::SourceResolver(), DefaultComponentFactory());
  EXPECT_EQ(r.summary.failed, 0);
  return base / "out";
}

fs::path OnlyRunDir(const fs::path& out) {
  for (const auto& e : fs::directory_iterator(out / "runs")) return e.path();
  return {};
}

TEST(ArmPictures, EachSectionsArcStartsAndEndsAtItsFramesAndLiesOnItsCircle) {
  const fs::path base = testing::TempDir("arc");
  const fs::path run_dir = OnlyRunDir(RealRun(base, false));
  ArmPictureOptions o;
  o.render = false;
  o.points_per_section = 17;
  const ArmPictureResult r = AnimateRun(run_dir, base / "pics" / "arm.gif", o);
  const std::vector<DataFrame> frames = ParseArmData(testing::Slurp(r.data));
  const RunLog log = ReadLogCsv((run_dir / "log.csv").string());
  ASSERT_GE(frames.size(), 10u);
  // The reference: solid grey in the GIF (libgd draws no dashes), dashed in the strip (cairo).
  const std::string script = testing::Slurp(r.script);
  const auto strip = script.find("pngcairo");
  ASSERT_NE(strip, std::string::npos);
  const std::string gif_part = script.substr(0, strip), strip_part = script.substr(strip);
  EXPECT_NE(gif_part.find("index 0 using 1:2:3 with lines lw 1.5 lc rgb '#9a9a9a'"),
            std::string::npos);
  EXPECT_EQ(gif_part.find("dt 2"), std::string::npos);
  // The 3d GIF: its key in the view's empty top right, a picture only a little wider than high
  // (it was 1.5 times, the key outside and empty space under it).
  EXPECT_NE(gif_part.find("set key at screen 0.98,0.92 right top"), std::string::npos);
  EXPECT_NE(gif_part.find(fmt::format("size {},{}", o.gif_size_px * 9 / 8, o.gif_size_px)),
            std::string::npos);
  EXPECT_NE(strip_part.find("with lines dt 2 lw 1.2 lc rgb 'black' notitle"), std::string::npos);
  // The strip's first panel starts right of the edge, room for the 3d plot's z label left of it.
  EXPECT_NE(strip_part.find("set origin 0.03,"), std::string::npos);
  EXPECT_EQ(strip_part.find("set origin 0,0.") , std::string::npos);
  EXPECT_EQ(frames.back().row, log.rows.size() - 1);  // the last instant is drawn

  const ArmModel model = ArmModel::FromYaml(base / "arm.yaml");
  ASSERT_EQ(model.num_sections(), 3);
  ArmData data = model.MakeData();
  double max_theta = 0;
  int bent_checked = 0;
  for (const auto& f : frames) {
    ASSERT_LT(f.row, log.rows.size());
    const LogRow& row = log.rows[f.row];
    EXPECT_EQ(f.time_s, row.time_s);
    Kinematics(model, data, row.q);
    // Expected parts, base to tip: the frames index table of arm_data.h.
    std::vector<std::pair<int, int>> section_frames;  // (base frame, end frame) per section
    std::vector<std::pair<int, int>> connector_frames;
    int fi = 0;
    for (int s = 0; s < model.num_segments(); ++s) {
      for (int i = 0; i < model.params().segments[s].sections; ++i, ++fi)
        section_frames.emplace_back(fi, fi + 1);
      connector_frames.emplace_back(fi, fi + 1);
      ++fi;
    }
    ASSERT_EQ(f.parts.size(), section_frames.size() + connector_frames.size());
    int sec = 0, con = 0;
    for (const auto& part : f.parts) {
      const auto [b, e] = part.kind == "section" ? section_frames[sec] : connector_frames[con];
      const Eigen::Vector3d start = data.frames[b].translation();
      const Eigen::Vector3d end = data.frames[e].translation();
      EXPECT_LT((part.points.front() - start).norm(), 1e-9) << part.kind << " " << part.index;
      EXPECT_LT((part.points.back() - end).norm(), 1e-9) << part.kind << " " << part.index;
      if (part.kind == "connector") {
        EXPECT_EQ(part.index, con);
        EXPECT_EQ(part.points.size(), 2u);
        ++con;
        continue;
      }
      EXPECT_EQ(part.index, sec);
      ASSERT_EQ(part.points.size(), 17u);
      // On the arc: the section bends about its base frame's axis (θy, −θx, 0); its centre lies
      // at radius L/θ from the base along the bending direction (θx, θy, 0)/θ (docs/design.md).
      const double tx = row.q(2 * sec), ty = row.q(2 * sec + 1);
      const double theta = std::hypot(tx, ty);
      const double L = model.section_length(sec);
      max_theta = std::max(max_theta, theta);
      // Equal arc steps: equal chords between neighbours.
      const double chord0 = (part.points[1] - part.points[0]).norm();
      for (std::size_t j = 1; j < part.points.size(); ++j)
        EXPECT_NEAR((part.points[j] - part.points[j - 1]).norm(), chord0, 1e-9);
      if (theta > 1e-3) {
        const double radius = L / theta;
        const Eigen::Isometry3d& base_frame = data.frames[b];
        const Eigen::Vector3d centre =
            base_frame.translation() + base_frame.linear() * Eigen::Vector3d(tx, ty, 0) / theta * radius;
        for (const auto& p : part.points)
          EXPECT_NEAR((p - centre).norm(), radius, 1e-9 * std::max(1.0, radius));
        ++bent_checked;
      } else {
        // Nearly straight: the arc length of the polyline is the section's length.
        double length = 0;
        for (std::size_t j = 1; j < part.points.size(); ++j)
          length += (part.points[j] - part.points[j - 1]).norm();
        EXPECT_NEAR(length, L, 1e-6);
      }
      ++sec;
    }
  }
  EXPECT_GT(max_theta, 0.05);  // the arc property was checked on visibly bent sections
  EXPECT_GT(bent_checked, static_cast<int>(frames.size()));
}

TEST(ArmPictures, AnimateWritesAnAnimatedGifAndAStripPng) {
  const fs::path base = testing::TempDir("gif");
  const fs::path out = RealRun(base, false);
  ArmPictureOptions o;
  o.max_frames = 6;
  o.view = ArmView::kXz;
  // The output directory of `softmpc run` (one run under runs/) is accepted as the run. The
  // gnuplot data and script go to a scratch directory under $TMPDIR, removed afterwards.
  const fs::path tmp = base / "tmpdir";
  fs::create_directories(tmp);
  const char* old_tmpdir = std::getenv("TMPDIR");
  const std::string saved = old_tmpdir ? old_tmpdir : "";
  ::setenv("TMPDIR", tmp.c_str(), 1);
  const ArmPictureResult r = AnimateRun(out, base / "pics" / "side.gif", o);
  if (old_tmpdir)
    ::setenv("TMPDIR", saved.c_str(), 1);
  else
    ::unsetenv("TMPDIR");
  ASSERT_TRUE(r.rendered) << r.problem;
  std::vector<std::string> written;
  for (const auto& e : fs::directory_iterator(base / "pics")) written.push_back(e.path().filename());
  std::sort(written.begin(), written.end());
  EXPECT_EQ(written, (std::vector<std::string>{"side.gif", "side_strip.png"}));
  EXPECT_TRUE(fs::is_empty(tmp)) << "the scratch directory was not removed";
  EXPECT_TRUE(r.data.empty() && r.script.empty());
  const std::string gif = testing::Slurp(base / "pics" / "side.gif");
  EXPECT_EQ(gif.substr(0, 6), "GIF89a");
  // One graphic control extension (0x21 0xF9 0x04) per animation frame.
  std::size_t frames = 0;
  for (std::size_t i = 0; (i = gif.find("\x21\xF9\x04", i)) != std::string::npos; ++i) ++frames;
  EXPECT_GE(frames, 6u);
  const std::string png = testing::Slurp(base / "pics" / "side_strip.png");
  EXPECT_EQ(png.substr(1, 3), "PNG");
  EXPECT_GT(png.size(), 10000u);
}

TEST(ArmPictures, BadRunDirectoryIsRefusedNamingWhatIsMissing) {
  const fs::path base = testing::TempDir("bad");
  ArmPictureOptions o;
  o.render = false;
  auto error = [&](const fs::path& dir) {
    try {
      AnimateRun(dir, base / "x.gif", o);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(error(base / "nope"), HasSubstr("nope: not a directory"));
  fs::create_directories(base / "empty");
  EXPECT_THAT(error(base / "empty"), HasSubstr("empty: no meta.json"));

  const fs::path run_dir = OnlyRunDir(RealRun(base / "real", false));
  const fs::path copy = base / "copy";
  fs::create_directories(copy);
  fs::copy_file(run_dir / "meta.json", copy / "meta.json");
  EXPECT_THAT(error(copy), HasSubstr("copy: no log.csv"));
  fs::copy_file(run_dir / "log.csv", copy / "log.csv");
  EXPECT_EQ(error(copy), "no error");
  // The arm the run used is gone: named, with the way out.
  fs::remove(base / "real" / "arm.yaml");
  EXPECT_THAT(error(copy), HasSubstr((base / "real" / "arm.yaml").string() + "'"));
  EXPECT_THAT(error(copy), HasSubstr("not found (pass --arm FILE)"));
  // An arm with other sections than the log's q columns.
  o.arm_file = testing::SourceDir() + "/config/arms/sopra.yaml";
  EXPECT_THAT(error(copy), HasSubstr("log.csv has 6 curvature columns"));
}

// Every href/src of the page, resolved against its directory, exists.
void ExpectLinksExist(const fs::path& page, const std::vector<std::string>& links) {
  for (const auto& l : links) {
    EXPECT_EQ(l.find("://"), std::string::npos) << "not a local link: " << l;
    EXPECT_NE(l.front(), '/') << "not a relative link: " << l;
    EXPECT_TRUE(fs::exists(page.parent_path() / l)) << page << " links " << l;
  }
}

TEST(ReportHtml, PageIsWellFormedAndLinksOnlyFilesThatExist) {
  // A real run: its plots and the arm strip are on the page.
  const fs::path real = RealRun(testing::TempDir("html"), true);
  const std::string html = testing::Slurp(real / "summary.html");
  const testing::HtmlCheck check = testing::CheckHtml(html);
  EXPECT_TRUE(check.ok) << check.problem;
  ExpectLinksExist(real / "summary.html", check.links);
  const std::set<std::string> links(check.links.begin(), check.links.end());
  EXPECT_TRUE(links.count("plots/short_circle__cvode_arm.png"));
  for (const auto& k : PlotKinds())
    EXPECT_TRUE(links.count(fmt::format("plots/short_circle__cvode_{}.png", k.kind))) << k.kind;
  EXPECT_TRUE(links.count("summary.csv"));
  EXPECT_THAT(html, HasSubstr("<th>metric</th><th>quasi_static</th>"));
  EXPECT_THAT(html, HasSubstr("<h2>short_circle on cvode</h2>"));

  // Fake runs (a 2-coordinate plant on a 4-coordinate arm): no strip, said on the page.
  WorkflowOptions o;
  o.suite.quiet = true;
  o.report_options.claims_markdown = "- **PASS** a claim <with> markup & an ampersand\n";
  const fs::path fake = testing::TempDir("fake") / "suite";
  RunSuiteFile(testing::TestData("fake_suite.yaml"), fake, o, testing::SourceResolver(),
               testing::MakeFakeComponents);
  const std::string fake_html = testing::Slurp(fake / "summary.html");
  const testing::HtmlCheck fake_check = testing::CheckHtml(fake_html);
  EXPECT_TRUE(fake_check.ok) << fake_check.problem;
  ExpectLinksExist(fake / "summary.html", fake_check.links);
  EXPECT_THAT(fake_html, HasSubstr("no arm strip for fake_circle on fake"));
  EXPECT_THAT(fake_html, HasSubstr("<strong>PASS</strong> a claim &lt;with&gt; markup &amp;"));
  EXPECT_FALSE(fs::exists(fake / "plots" / "fake_circle__fake_arm.png"));
  EXPECT_TRUE(std::count(fake_check.links.begin(), fake_check.links.end(),
                         "plots/fake_square__fake_pressure.png"));
}

// paper.html's figure sections link into the figure directories: every link exists.
TEST(ReportHtml, PaperPageLinksIntoTheFigureDirectories) {
  const fs::path out = testing::TempDir("paper");
  WorkflowOptions o;
  o.suite.quiet = true;
  RunSuiteFile(testing::TestData("fake_suite.yaml"), out / "fig", o, testing::SourceResolver(),
               testing::MakeFakeComponents);
  const std::vector<RunRecord> runs = LoadRuns(out / "fig");
  const std::string body = PaperFigureHtml(out, "fig", "a fake figure", runs, "- **FAIL** x\n");
  testing::WriteText(out / "paper.html", HtmlPage("paper", body));
  const testing::HtmlCheck check = testing::CheckHtml(testing::Slurp(out / "paper.html"));
  EXPECT_TRUE(check.ok) << check.problem;
  ExpectLinksExist(out / "paper.html", check.links);
  const std::set<std::string> links(check.links.begin(), check.links.end());
  EXPECT_TRUE(links.count("fig/summary.html"));
  EXPECT_TRUE(links.count("fig/plots/fake_circle__fake_error.png"));
  EXPECT_THAT(body, HasSubstr("<h2>fake_square on fake</h2>"));
  EXPECT_THAT(body, HasSubstr("<strong>FAIL</strong> x"));
}

// The checker itself rejects what a broken writer would produce.
TEST(ReportHtml, CheckerRejectsMalformedPages) {
  const std::string ok = HtmlPage("t", "<p>a &amp; b<img src=\"x.png\" alt=\"x\"></p>\n");
  EXPECT_TRUE(testing::CheckHtml(ok).ok) << testing::CheckHtml(ok).problem;
  EXPECT_EQ(testing::CheckHtml(ok).links, std::vector<std::string>{"x.png"});
  for (const char* bad : {"<p>unclosed", "<p><b>crossed</p></b>", "</p>", "<p>a & b</p>",
                          "<p>a < b</p>", "<img src=x.png>", "<p class=\"x>y</p>"}) {
    EXPECT_FALSE(testing::CheckHtml(HtmlPage("t", bad)).ok) << bad;
  }
  EXPECT_FALSE(testing::CheckHtml("<p>no doctype</p>").ok);
}

}  // namespace
}  // namespace softmpc
