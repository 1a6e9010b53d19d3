#include "reports/arm_pictures.h"

#include <fmt/core.h>

#include <stdlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <optional>
#include <stdexcept>

#include "experiments/output.h"
#include "model/kinematics.h"
#include "reports/gnuplot.h"

namespace softmpc {

namespace fs = std::filesystem;

void SampleBackbone(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                    int points_per_section, ArmBackbone* out) {
  if (points_per_section < 2)
    throw std::invalid_argument(
        fmt::format("points_per_section: expected >= 2, got {}", points_per_section));
  if (q.size() != model.nq())
    throw std::invalid_argument(fmt::format("q: expected {} entries, got {}", model.nq(), q.size()));
  Kinematics(model, data, q);
  out->parts.clear();
  SectionTransform sub;
  int f = 0, section = 0;
  for (int s = 0; s < model.num_segments(); ++s) {
    const SegmentParams& sp = model.params().segments[s];
    for (int i = 0; i < sp.sections; ++i, ++section, ++f) {
      ArmBackbone::Part part;
      part.kind = ArmBackbone::Kind::kSection;
      part.index = section;
      const Eigen::Isometry3d& base = data.section_base[section];
      const double length = model.section_length(section);
      const double tx = q(2 * section), ty = q(2 * section + 1);
      for (int j = 0; j < points_per_section; ++j) {
        // The sub-arc from the base to arc length s·L has the section's curvature: (s·θx, s·θy).
        const double frac = j == points_per_section - 1 ? 1.0 : double(j) / (points_per_section - 1);
        SectionKinematics(frac * length, frac * tx, frac * ty, &sub);
        part.points.push_back(base.translation() + base.linear() * sub.t);
      }
      out->parts.push_back(std::move(part));
    }
    ++f;  // the connector's end frame
    if (sp.connector_length_m > 0) {
      ArmBackbone::Part part;
      part.kind = ArmBackbone::Kind::kConnector;
      part.index = s;
      part.points = {data.frames[f - 1].translation(), data.frames[f].translation()};
      out->parts.push_back(std::move(part));
    }
  }
  out->tip = data.tip;
}

ArmView ParseArmView(const std::string& name) {
  if (name == "3d") return ArmView::k3d;
  if (name == "xz") return ArmView::kXz;
  if (name == "xy") return ArmView::kXy;
  throw std::invalid_argument(fmt::format("view '{}': expected 3d, xz or xy", name));
}

const char* ArmViewName(ArmView view) {
  switch (view) {
    case ArmView::k3d: return "3d";
    case ArmView::kXz: return "xz";
    case ArmView::kXy: return "xy";
  }
  return "?";
}

ArmModel RunArm(const RunRecord& run, const std::string& arm_file) {
  const std::string file = arm_file.empty() ? run.scenario.arm_file : arm_file;
  const std::string whence = arm_file.empty() ? " (meta.json scenario.arm)" : "";
  if (file.empty()) throw std::runtime_error(fmt::format("run {}: no arm file recorded", run.id));
  if (!fs::is_regular_file(file))
    throw std::runtime_error(fmt::format("run {}: arm file '{}'{} not found (pass --arm FILE)",
                                         run.id, file, whence));
  ArmModel model = ArmModel::FromYaml(file);
  if (run.log.nq != model.nq())
    throw std::runtime_error(fmt::format(
        "run {}: log.csv has {} curvature columns (q0_rad..), the arm file '{}' has {} sections "
        "({} coordinates)",
        run.id, run.log.nq, file, model.num_sections(), model.nq()));
  return model;
}

namespace {

// One run drawn: its model, the backbone at each chosen log row, written as data files.
struct DrawnRun {
  const RunRecord* run = nullptr;
  std::string colour;
  std::vector<std::size_t> rows;
  std::string arm_file, marks_file, tip_file;  // names relative to the output directory
};

struct Bounds {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY);
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-INFINITY);
  void Add(const Eigen::Vector3d& p) {
    if (!p.allFinite()) return;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
};

std::string Point(const Eigen::Vector3d& p) { return fmt::format("{} {} {}", p.x(), p.y(), p.z()); }

// Writes the arm, marks and tip-path data of `d` (rows already chosen) into dir; extends bounds.
void WriteRunData(const DrawnRun& d, const fs::path& dir, const ArmPictureOptions& o,
                  Bounds* bounds) {
  const ArmModel model = RunArm(*d.run, o.arm_file);
  ArmData data = model.MakeData();
  ArmBackbone bb;
  std::string arm = fmt::format(
      "# softmpc arm backbone of run {} (world frame, m): x_m y_m z_m part (0 section, 1 "
      "connector)\n",
      d.run->id);
  std::string marks = "# per frame: model tip, measured tip, reference (x_m y_m z_m)\n";
  for (std::size_t k = 0; k < d.rows.size(); ++k) {
    const LogRow& row = d.run->log.rows[d.rows[k]];
    if (!row.q.allFinite())
      throw std::runtime_error(fmt::format("run {}: log.csv row {} (t = {} s): q is not finite",
                                           d.run->id, d.rows[k] + 2, row.time_s));
    SampleBackbone(model, data, row.q, o.points_per_section, &bb);
    if (k) arm += "\n\n";
    arm += fmt::format("# frame {} row {} time_s {}\n", k, d.rows[k], row.time_s);
    for (std::size_t p = 0; p < bb.parts.size(); ++p) {
      const auto& part = bb.parts[p];
      const bool section = part.kind == ArmBackbone::Kind::kSection;
      if (p) arm += "\n";
      arm += fmt::format("# {} {}\n", section ? "section" : "connector", part.index);
      for (const auto& pt : part.points) {
        arm += fmt::format("{} {}\n", Point(pt), section ? 0 : 1);
        bounds->Add(pt);
      }
    }
    if (k) marks += "\n\n";
    marks += fmt::format("{}\n{}\n{}\n", Point(bb.tip), Point(row.tip), Point(row.ref));
  }
  std::string tip = "# measured tip path, every log row: x_m y_m z_m\n";
  for (const auto& row : d.run->log.rows) {
    tip += Point(row.tip) + "\n";
    bounds->Add(row.tip);
  }
  WriteFileAtomic(dir / d.arm_file, arm);
  WriteFileAtomic(dir / d.marks_file, marks);
  WriteFileAtomic(dir / d.tip_file, tip);
}

// Reference path (index 0), obstacle outlines (index 1, if any), the base mount (index 2).
std::string SceneData(const RunRecord& run, ArmView view, int outline_points, double mount_m,
                      Bounds* bounds) {
  std::string out = "# index 0: reference path; 1: obstacle outlines; 2: base mount (m)\n";
  for (const auto& row : run.log.rows) {
    out += Point(row.ref) + "\n";
    bounds->Add(row.ref);
  }
  out += "\n\n";
  bool any = false;
  for (const auto& ob : run.scenario.obstacles) {
    // Circles through the centre in the view plane (two more planes in 3d).
    std::vector<std::pair<int, int>> planes;
    if (view == ArmView::kXz) planes = {{0, 2}};
    if (view == ArmView::kXy) planes = {{0, 1}};
    if (view == ArmView::k3d) planes = {{0, 1}, {0, 2}, {1, 2}};
    for (const auto& [a, b] : planes) {
      for (const auto& line : ObstacleOutlines(ob, a, b, outline_points)) {
        if (any) out += "\n";
        any = true;
        for (const Eigen::Vector3d& p : line) {
          out += Point(p) + "\n";
          bounds->Add(p);
        }
      }
    }
  }
  if (!any) out += "nan nan nan\n";  // keeps the index numbering
  out += "\n\n";
  const Eigen::Vector3d a(-mount_m, 0, 0), b(mount_m, 0, 0);
  out += Point(a) + "\n" + Point(b) + "\n";
  bounds->Add(a);
  bounds->Add(b);
  return out;
}

std::vector<std::size_t> EvenRows(std::size_t n, int count) {
  std::vector<std::size_t> rows;
  if (n == 0) return rows;
  if (count <= 1 || n == 1) return {n - 1};
  const std::size_t m = std::min<std::size_t>(count, n);
  for (std::size_t j = 0; j < m; ++j) rows.push_back(j * (n - 1) / (m - 1));
  return rows;
}

std::vector<std::size_t> StrideRows(std::size_t n, int max_frames) {
  std::vector<std::size_t> rows;
  if (n == 0) return rows;
  const std::size_t stride = std::max<std::size_t>(1, (n + max_frames - 1) / std::max(1, max_frames));
  for (std::size_t r = 0; r < n; r += stride) rows.push_back(r);
  if (rows.back() != n - 1) rows.push_back(n - 1);
  return rows;
}

struct Axes {
  std::string plot, x, connector;  // command, using-columns for lines and for connectors
};

Axes AxesFor(ArmView view) {
  switch (view) {
    case ArmView::kXz: return {"plot", "1:3", "1:($4==1?$3:1/0)"};
    case ArmView::kXy: return {"plot", "1:2", "1:($4==1?$2:1/0)"};
    case ArmView::k3d: break;
  }
  return {"splot", "1:2:3", "1:2:($4==1?$3:1/0)"};
}

std::string RangeSettings(ArmView view, const Bounds& b, double margin) {
  const Eigen::Vector3d span = (b.hi - b.lo).cwiseMax(1e-3);
  const double pad = margin * span.maxCoeff();
  const Eigen::Vector3d lo = b.lo.array() - pad, hi = b.hi.array() + pad;
  auto range = [&](const char* axis, int i) {
    return fmt::format("set {}range [{}:{}]\n", axis, lo[i], hi[i]);
  };
  std::string s = "set grid\n";
  if (view == ArmView::k3d) {
    s += range("x", 0) + range("y", 1) + range("z", 2);
    s += "set view 62, 32\nset view equal xyz\nset xyplane at " + fmt::format("{}\n", lo[2]);
    s += "set xlabel 'x (m)'\nset ylabel 'y (m)'\nset zlabel 'z (m)' rotate parallel\n";
    s += "set xtics 0.1\nset ytics 0.1\nset ztics 0.1\n";
  } else {
    const int v = view == ArmView::kXz ? 2 : 1;
    s += range("x", 0) + range("y", v);
    s += fmt::format("set size ratio -1\nset xlabel 'x (m)'\nset ylabel '{} (m)'\n",
                     view == ArmView::kXz ? "z" : "y");
  }
  return s;
}

// One panel: the plot command drawing run d at its frame k.
// The reference path's style: dashed black, or, in a GIF (libgd draws no dashes), solid grey.
std::string ReferenceStyle(bool gif) {
  return gif ? "with lines lw 1.5 lc rgb '#9a9a9a'" : "with lines dt 2 lw 1.2 lc rgb 'black'";
}

std::string PanelPlot(const DrawnRun& d, std::size_t k, ArmView view, const std::string& scene,
                      bool obstacles, bool key, bool gif = false) {
  const Axes a = AxesFor(view);
  const std::string c = GnuplotQuote(d.colour);
  auto title = [&](const std::string& t) { return key ? "title " + GnuplotQuote(t) : "notitle"; };
  std::string p = a.plot + " ";
  p += fmt::format("{} index 0 using {} {} {}", GnuplotQuote(scene), a.x, ReferenceStyle(gif),
                   title("reference"));
  if (obstacles)
    p += fmt::format(", {} index 1 using {} with lines lw 1.5 lc rgb '#777777' {}",
                     GnuplotQuote(scene), a.x, title("obstacle"));
  p += fmt::format(", {} index 2 using {} with lines lw 5 lc rgb '#444444' notitle",
                   GnuplotQuote(scene), a.x);
  p += fmt::format(", {} every ::0::{} using {} with lines lw 0.8 lc rgb {} {}",
                   GnuplotQuote(d.tip_file), d.rows[k], a.x, c, title("tip path (measured)"));
  p += fmt::format(", {} index {} using {} with lines lw 4 lc rgb {} {}", GnuplotQuote(d.arm_file),
                   k, a.x, c, title("arm (PCC sections)"));
  p += fmt::format(", {} index {} using {} with lines lw 6 lc rgb '#222222' {}",
                   GnuplotQuote(d.arm_file), k, a.connector, title("connectors"));
  p += fmt::format(
      ", {} index {} every ::0::0 using {} with points pt 7 ps 1.2 lc rgb {} {}",
      GnuplotQuote(d.marks_file), k, a.x, c, title("tip (model)"));
  p += fmt::format(", {} index {} every ::1::1 using {} with points pt 6 ps 1.6 lc rgb 'black' {}",
                   GnuplotQuote(d.marks_file), k, a.x, title("tip (measured)"));
  p += fmt::format(", {} index {} every ::2::2 using {} with points pt 2 ps 1.6 lc rgb 'black' {}",
                   GnuplotQuote(d.marks_file), k, a.x, title("reference now"));
  return p + "\n";
}

// Strips place their panels by hand (origin and size), leaving room for the title on top and a
// key panel across the bottom: a layout's key would shrink the first panel, and 3d plots ignore
// layout margins.
struct StripGeometry {
  int rows = 1, cols = 1;
  double bottom = 0, top = 0;  // screen fractions for the key and the title
};

StripGeometry Geometry(int rows, int cols, const ArmPictureOptions& o) {
  const double height = static_cast<double>(o.panel_height_px) * rows + o.strip_key_px +
                        o.strip_title_px;
  return {rows, cols, o.strip_key_px / height, o.strip_title_px / height};
}

std::string PanelPlace(const StripGeometry& g, int row, int col) {
  // A strip's panels start a little right of the picture's edge: a 3d plot draws its z label
  // left of its own area, which the first panel would otherwise lose.
  constexpr double kLeftInset = 0.03;
  const double h = (1 - g.bottom - g.top) / g.rows, w = (1 - kLeftInset) / g.cols;
  return fmt::format("set origin {},{}\nset size {},{}\n", kLeftInset + col * w,
                     g.bottom + (g.rows - 1 - row) * h, w, h);
}

// The key of a strip: NaN curves in the panels' styles, one arm entry per run.
std::string KeyPanel(const StripGeometry& g,
                     const std::vector<std::pair<std::string, std::string>>& arms,  // label, colour
                     bool obstacles) {
  std::vector<std::string> e{"NaN with lines dt 2 lw 1.2 lc rgb 'black' title 'reference'"};
  if (obstacles) e.push_back("NaN with lines lw 1.5 lc rgb '#777777' title 'obstacle'");
  for (const auto& [label, colour] : arms)
    e.push_back(fmt::format("NaN with lines lw 4 lc rgb {} title {}", GnuplotQuote(colour),
                            GnuplotQuote(label)));
  e.push_back("NaN with lines lw 6 lc rgb '#222222' title 'connectors'");
  e.push_back("NaN with lines lw 0.8 lc rgb 'black' title 'tip path (measured, arm colour)'");
  e.push_back("NaN with points pt 7 ps 1.2 lc rgb 'black' title 'tip (model, arm colour)'");
  e.push_back("NaN with points pt 6 ps 1.6 lc rgb 'black' title 'tip (measured)'");
  e.push_back("NaN with points pt 2 ps 1.6 lc rgb 'black' title 'reference now'");
  return GnuplotKeyPanel(g.bottom, e);
}

std::string WithStem(const fs::path& file, const std::string& suffix) {
  return file.stem().string() + suffix;
}

// A fresh directory under the system's temporary directory ($TMPDIR, else /tmp), removed with
// everything in it when this goes out of scope.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& prefix) {
    std::error_code ec;
    fs::path tmp = fs::temp_directory_path(ec);
    if (ec) tmp = "/tmp";
    std::string name = (tmp / (prefix + "XXXXXX")).string();
    if (::mkdtemp(name.data()) == nullptr)
      throw std::runtime_error(
          fmt::format("cannot create a temporary directory {}: {}", name, std::strerror(errno)));
    path_ = name;
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// from -> to, replacing `to` whole (a rename, or across file systems a copy written atomically).
void MoveFile(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::rename(from, to, ec);
  if (ec) WriteFileAtomic(to, ReadFile(from));
}


}  // namespace

ArmPictureResult AnimateRun(const fs::path& run_dir, const fs::path& gif,
                            const ArmPictureOptions& o) {
  if (!fs::is_directory(run_dir))
    throw std::runtime_error(fmt::format("{}: not a directory", run_dir.string()));
  fs::path dir = run_dir;
  if (!fs::exists(dir / "meta.json")) {
    std::vector<fs::path> found;
    if (fs::is_directory(dir / "runs")) {
      for (const auto& e : fs::directory_iterator(dir / "runs")) {
        if (e.is_directory() && e.path().filename().string().rfind(".tmp-", 0) != 0 &&
            fs::exists(e.path() / "meta.json"))
          found.push_back(e.path());
      }
    }
    if (found.empty())
      throw std::runtime_error(fmt::format(
          "{}: no meta.json (not a run directory: expected meta.json and log.csv, as softmpc "
          "run writes under <out>/runs/<id>/)",
          run_dir.string()));
    if (found.size() > 1) {
      std::sort(found.begin(), found.end());
      throw std::runtime_error(fmt::format("{}: holds {} runs; name one, e.g. {}", run_dir.string(),
                                           found.size(), found.front().string()));
    }
    dir = found.front();
  }
  if (!fs::exists(dir / "log.csv"))
    throw std::runtime_error(
        fmt::format("{}: no log.csv (the run did not finish, or this is not a run directory)",
                    dir.string()));
  const std::vector<RunRecord> runs = LoadRuns(dir);
  const RunRecord& run = runs.front();
  if (run.log.rows.empty()) throw std::runtime_error(fmt::format("{}/log.csv: no rows", dir.string()));

  ArmPictureResult result;
  result.gif = gif;
  const fs::path out_dir = gif.has_parent_path() ? gif.parent_path() : fs::path(".");
  fs::create_directories(out_dir);
  result.strip = gif.has_parent_path() ? out_dir / WithStem(gif, "_strip.png")
                                       : fs::path(WithStem(gif, "_strip.png"));
  // Rendering draws from data and a script in a scratch directory, so only the GIF and the strip
  // land next to `gif`; --no-render (render false) writes the data and the script there instead.
  std::optional<ScratchDir> scratch;
  if (o.render) scratch.emplace("softmpc-animate-");
  const fs::path work = o.render ? scratch->path() : out_dir;
  result.data = work / WithStem(gif, ".dat");
  result.script = work / WithStem(gif, ".gp");

  Bounds bounds;
  DrawnRun anim{&run, ControllerColour(0), StrideRows(run.log.rows.size(), o.max_frames),
                WithStem(gif, ".dat"), WithStem(gif, "_marks.dat"), WithStem(gif, "_tip.dat")};
  WriteRunData(anim, work, o, &bounds);
  DrawnRun still{&run, anim.colour, EvenRows(run.log.rows.size(), o.strip_instants),
                 WithStem(gif, "_strip.dat"), WithStem(gif, "_strip_marks.dat"), anim.tip_file};
  WriteRunData(still, work, o, &bounds);
  const std::string scene = WithStem(gif, "_scene.dat");
  WriteFileAtomic(work / scene,
                  SceneData(run, o.view, o.outline_points, o.mount_half_width_m, &bounds));
  const bool obstacles = !run.scenario.obstacles.empty();
  const std::string label = fmt::format("{} ({}, {}, seed {})", run.scenario.name,
                                        run.scenario.controller.name, run.scenario.plant.name,
                                        run.scenario.seed);

  const double period_s = run.log.rows.size() > 1
                              ? (run.log.rows.back().time_s - run.log.rows.front().time_s) /
                                    (run.log.rows.size() - 1)
                              : run.scenario.control_period_s();
  const std::size_t stride = anim.rows.size() > 1 ? anim.rows[1] - anim.rows[0] : 1;
  // GIF delays are in hundredths of a second: play in real time where the format allows.
  const int delay = std::max(2, static_cast<int>(std::lround(100 * period_s * stride)));
  // The 3d view leaves its top right empty (the arm hangs from the top centre): the key goes
  // there, boxed, and the picture is only a little wider than high; the flat views keep the key
  // outside on the right.
  const bool view_3d = o.view == ArmView::k3d;
  std::string gp = "set datafile commentschars '#'\n";
  gp += view_3d ? "set key at screen 0.98,0.92 right top noenhanced box opaque\n"
                : "set key outside right top noenhanced\n";
  gp += RangeSettings(o.view, bounds, o.range_margin);
  gp += fmt::format("set terminal gif animate delay {} size {},{} noenhanced\nset output {}\n",
                    delay, view_3d ? o.gif_size_px * 9 / 8 : o.gif_size_px + o.gif_size_px / 2,
                    o.gif_size_px,
                    GnuplotQuote(gif.filename().string()));
  for (std::size_t k = 0; k < anim.rows.size(); ++k) {
    gp += fmt::format("set title {}\n",
                      GnuplotQuote(fmt::format("{}: t = {:.2f} s",
                                               label, run.log.rows[anim.rows[k]].time_s)));
    gp += PanelPlot(anim, k, o.view, scene, obstacles, true, /*gif=*/true);
  }
  gp += "unset output\n";
  const int n = static_cast<int>(still.rows.size());
  const StripGeometry geo = Geometry(1, n, o);
  gp += fmt::format("set terminal pngcairo size {},{} noenhanced\nset output {}\n",
                    o.panel_width_px * n,
                    o.panel_height_px + o.strip_key_px + o.strip_title_px,
                    GnuplotQuote(result.strip.filename().string()));
  gp += fmt::format("set multiplot title {}\nunset key\n", GnuplotQuote(label));
  for (int k = 0; k < n; ++k) {
    gp += PanelPlace(geo, 0, k);
    gp += fmt::format("set title 't = {:.2f} s'\n", run.log.rows[still.rows[k]].time_s);
    gp += PanelPlot(still, k, o.view, scene, obstacles, false);
  }
  gp += KeyPanel(geo, {{"arm (PCC sections)", still.colour}}, obstacles);
  gp += "unset multiplot\nunset output\n";
  WriteFileAtomic(result.script, gp);
  if (o.render) {
    result.rendered = RunGnuplot(o.gnuplot, work, result.script.filename(), &result.problem);
    if (result.rendered) {
      MoveFile(work / gif.filename(), out_dir / gif.filename());
      MoveFile(work / result.strip.filename(), result.strip);
    }
    result.data.clear();  // removed with the scratch directory
    result.script.clear();
  }
  return result;
}

bool WriteArmStrip(const std::vector<const RunRecord*>& runs, const std::vector<std::string>& colours,
                   const fs::path& png, const ArmPictureOptions& o, std::string* why) {
  if (runs.empty()) {
    *why = "no runs to draw";
    return false;
  }
  const fs::path dir = png.has_parent_path() ? png.parent_path() : fs::path(".");
  fs::create_directories(dir);
  Bounds bounds;
  std::vector<DrawnRun> drawn;
  std::size_t rows = runs.front()->log.rows.size();
  for (const auto* r : runs) rows = std::min(rows, r->log.rows.size());
  if (rows == 0) {
    *why = "a run has no log rows";
    return false;
  }
  // The same instants (row indices) for every run: they share the scenario's control rate.
  const std::vector<std::size_t> instants = EvenRows(rows, o.strip_instants);
  try {
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const std::string base = WithStem(png, fmt::format("_{}", i));
      DrawnRun d{runs[i], colours.at(i), instants, base + ".dat", base + "_marks.dat",
                 base + "_tip.dat"};
      WriteRunData(d, dir, o, &bounds);
      drawn.push_back(d);
    }
  } catch (const std::exception& e) {
    *why = e.what();
    return false;
  }
  const RunRecord& first = *runs.front();
  const std::string scene = WithStem(png, "_scene.dat");
  WriteFileAtomic(dir / scene, SceneData(first, o.view, o.outline_points, o.mount_half_width_m, &bounds));
  const bool obstacles = !first.scenario.obstacles.empty();
  const int n = static_cast<int>(instants.size());
  const int m = static_cast<int>(drawn.size());
  std::string gp = "set datafile commentschars '#'\nset key below noenhanced\n";
  gp += RangeSettings(o.view, bounds, o.range_margin);
  const StripGeometry geo = Geometry(m, n, o);
  gp += fmt::format("set terminal pngcairo size {},{} noenhanced\nset output {}\n",
                    o.panel_width_px * n, o.panel_height_px * m + o.strip_key_px + o.strip_title_px,
                    GnuplotQuote(png.filename().string()));
  gp += fmt::format("set multiplot title {}\nunset key\n",
                    GnuplotQuote(fmt::format("{} on {}: the arm (first seed of each controller)",
                                             first.scenario.name, first.scenario.plant.name)));
  std::vector<std::pair<std::string, std::string>> arms;
  for (const auto& d : drawn) arms.emplace_back("arm: " + d.run->scenario.controller.name, d.colour);
  for (int i = 0; i < m; ++i) {
    for (int k = 0; k < n; ++k) {
      gp += PanelPlace(geo, i, k);
      gp += fmt::format("set title {}\n",
                        GnuplotQuote(fmt::format("{}, t = {:.2f} s", drawn[i].run->scenario.controller.name,
                                                 drawn[i].run->log.rows[instants[k]].time_s)));
      gp += PanelPlot(drawn[i], k, o.view, scene, obstacles, false);
    }
  }
  gp += KeyPanel(geo, arms, obstacles);
  gp += "unset multiplot\nunset output\n";
  const fs::path script = dir / WithStem(png, ".gp");
  WriteFileAtomic(script, gp);
  if (!o.render) return true;
  return RunGnuplot(o.gnuplot, dir, script.filename(), why);
}

}  // namespace softmpc
