#include "hdpv/pipeline/report.h"

#include <cmath>
#include <sstream>

#include "hdpv/pipeline/report_svg.h"
#include "report_plots.h"

namespace hdpv::pipeline {
namespace {

using svg::Escape;
using svg::Num;

constexpr const char* kStyle = R"(
body{font:14px/1.45 system-ui,sans-serif;margin:0;color:#222;background:#fff}
main{max-width:1340px;margin:0 auto;padding:8px 20px 40px}
h1{font-size:22px;margin:14px 0 4px}h2{font-size:18px;margin:28px 0 6px;border-bottom:1px solid #ddd}
h3{font-size:15px;margin:16px 0 4px}
svg.plot{width:100%;height:auto;display:block;margin:4px 0}
svg.plot text{font:12px system-ui,sans-serif;fill:#333}svg.plot text.axis{font-size:13px;fill:#111}
svg.plot text.small{font-size:11px;fill:#555}
.cap{color:#555;font-size:13px;margin:2px 0 10px;max-width:1200px}
.row{display:flex;gap:20px;flex-wrap:wrap}.row>div{flex:1 1 600px;min-width:0}
.toggles label{margin-right:16px;white-space:nowrap;font-size:13px}
table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #d6d6d6;padding:3px 8px;text-align:left;
vertical-align:top}th{background:#f6f6f6;font-weight:600}
table.metrics{width:100%}table.metrics td{width:16%}table.metrics th{width:17%}
.loops{max-height:420px;overflow:auto;display:block}.loops td{word-break:break-word}
.snap{display:grid;grid-template-columns:1fr 1fr;gap:10px 16px}.snap figure.wide{grid-column:1/3}.snap figure{margin:0}
.snap img{width:100%;display:block;border:1px solid #ccc}.snap figcaption{font-size:12px;color:#444}
.key span{display:inline-block;width:10px;height:10px;border-radius:5px;margin:0 4px 0 12px;vertical-align:-1px}
pre{background:#f4f4f4;padding:1em;max-height:300px;overflow:auto;font-size:12px}
#report-status{font-size:12px;color:#666;margin-top:30px}
#report-status[data-status=error]{color:#b00;font-weight:600}
)";

// Toggles, and the page's own check once everything is loaded: every plot
// has a visible data mark, every image decoded, no script error. The verdict
// goes to #report-status (data-status ok | error) for the browser test.
constexpr const char* kScript = R"(
var hdpvErrors=[];
window.addEventListener('error',function(e){hdpvErrors.push(String(e.message||e));});
window.addEventListener('load',function(){
  var st=document.getElementById('report-status');
  try{
    // #only=sec-head,sec-top: just those sections (for screenshots).
    var only=/^#only=(.+)$/.exec(location.hash);
    if(only){
      var keep=only[1].split(',');
      document.querySelectorAll('main>section').forEach(function(x){
        if(keep.indexOf(x.id)<0)x.style.display='none';});
      window.scrollTo(0,0);
    }
    document.querySelectorAll('input[data-t]').forEach(function(b){
      var apply=function(){document.querySelectorAll('.'+b.dataset.t).forEach(function(g){
        g.style.display=b.checked?'':'none';});};
      b.addEventListener('change',apply);apply();
    });
    var drawn=[],empty=[],bad=[];
    document.querySelectorAll('svg.plot').forEach(function(p){
      var ok=false;
      p.querySelectorAll('.d').forEach(function(m){
        if(!ok){var b=m.getBBox();ok=b.width>0||b.height>0;}});
      (ok?drawn:empty).push(p.id);
    });
    document.querySelectorAll('img').forEach(function(i){if(!i.complete||!i.naturalWidth)bad.push(i.alt);});
    var want=+st.dataset.expected;
    if(only){
      want=drawn.length;empty=[];bad=[];
      document.querySelectorAll('main>section').forEach(function(x){
        if(x.style.display!=='none')x.querySelectorAll('svg.plot').forEach(function(p){
          if(drawn.indexOf(p.id)<0)empty.push(p.id);});});
    }
    var ok=!hdpvErrors.length&&!empty.length&&!bad.length&&drawn.length===want;
    st.dataset.status=ok?'ok':'error';
    st.dataset.drawn=drawn.join(' ');
    st.dataset.width=document.documentElement.scrollWidth+'/'+window.innerWidth;
    st.dataset.height=document.documentElement.scrollHeight;
    st.textContent=(ok?'Page check passed: ':'Page check FAILED: ')+drawn.length+' of '+want+' plots drawn, '+
      (document.images.length-bad.length)+' images'+(empty.length?'; empty plots: '+empty.join(', '):'')+
      (bad.length?'; images not decoded: '+bad.join(', '):'')+
      (hdpvErrors.length?'; script errors: '+hdpvErrors.join(' | '):'');
    if(only){st.style.display='none';st.dataset.height=document.documentElement.scrollHeight;}
  }catch(e){st.dataset.status='error';st.textContent='Page check FAILED: '+e;}
});
)";

std::string Toggle(const std::string& cls, const std::string& label, bool on) {
  return "<label><input type='checkbox' data-t='" + cls + "'" + (on ? " checked" : "") + "> " + label +
         "</label>";
}

std::string MetricsTable(const ReportInput& in) {
  std::string s = "<table class='metrics'>";
  for (size_t i = 0; i < in.metrics.size(); i += 3) {
    s += "<tr>";
    for (size_t k = i; k < i + 3; ++k) {
      if (k < in.metrics.size()) {
        s += "<th>" + Escape(in.metrics[k].first) + "</th><td>" + Escape(in.metrics[k].second) + "</td>";
      } else {
        s += "<th></th><td></td>";
      }
    }
    s += "</tr>";
  }
  return s + "</table>";
}

std::string LoopTable(const ReportInput& in) {
  if (in.loops.empty()) return "<p class='cap'>No loop candidate reached geometric verification.</p>";
  constexpr size_t kMaxRows = 400;
  std::string s = "<details><summary>Every candidate that reached geometric verification (" +
                  std::to_string(in.loops.size()) +
                  ")</summary><table class='loops'><tr><th>result</th><th>query frame</th><th>candidate "
                  "frame</th><th>BoW score</th><th>3D inliers</th><th>pose inliers</th><th>above the "
                  "road</th><th>moved (m)</th><th>why rejected</th></tr>";
  for (size_t i = 0; i < in.loops.size() && i < kMaxRows; ++i) {
    const auto& l = in.loops[i];
    s += "<tr><td style='color:" + std::string(l.closed ? report::kLoopColour : report::kRejectedColour) +
         "'>" + (l.closed ? "closed" : "rejected") + "</td><td>" + std::to_string(l.query_frame) +
         "</td><td>" + std::to_string(l.candidate_frame) + "</td><td>" + Num(l.bow_score, 3) + "</td><td>" +
         std::to_string(l.inliers) + "</td><td>" + std::to_string(l.pose_inliers) + "</td><td>" +
         std::to_string(l.structure_inliers) + "</td><td>" + (l.closed ? Num(l.correction_m, 2) : "") +
         "</td><td>" + Escape(l.reason) + "</td></tr>";
  }
  s += "</table>";
  if (in.loops.size() > kMaxRows)
    s += "<p class='cap'>First " + std::to_string(kMaxRows) + " shown; loops.csv has all.</p>";
  return s + "</details>";
}

// The snapshots' depth scale: log range, near red, far blue.
std::string DepthScale() {
  const int w = 420, x0 = 10, x1 = w - 20;
  std::string s = "<svg width='" + std::to_string(w) + "' height='40' viewBox='0 0 " + std::to_string(w) +
                  " 40'><defs><linearGradient id='depth-scale'>";
  for (int i = 0; i <= 10; ++i)
    s += "<stop offset='" + Num(i / 10.0, 2) + "' stop-color='" + svg::Hex(svg::Turbo(1 - i / 10.0)) + "'/>";
  s += "</linearGradient></defs><rect x='" + std::to_string(x0) + "' y='4' width='" +
       std::to_string(x1 - x0) + "' height='12' fill='url(#depth-scale)' stroke='#777'/>";
  for (double r : {1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0}) {
    const double x = x0 + std::log(r / kDepthMinM) / std::log(kDepthMaxM / kDepthMinM) * (x1 - x0);
    s += "<path d='M" + Num(x) + " 16v4' stroke='#555'/><text x='" + Num(x) +
         "' y='32' text-anchor='middle' font-size='11'>" + Num(r) + (r == 100.0 ? " m" : "") + "</text>";
  }
  return s + "</svg>";
}

std::string Snapshots(const ReportInput& in) {
  if (in.snapshots.empty()) return "<p class='cap'>No frame snapshots were recorded.</p>";
  std::string s =
      "<p class='key'>Features:<span style='background:" + std::string(report::kLidarColour) +
      "'></span>LiDAR return in the pixel<span style='background:" + report::kDensifiedColour +
      "'></span>densified<span style='background:" + report::kTriangulatedColour +
      "'></span>triangulated map point<span style='background:" + report::kNoDepthColour +
      "'></span>no depth; filled = tracked, ring = not matched.</p><div>Depth (range along the ray): " +
      DepthScale() + "</div>";
  for (const FrameSnapshot& f : in.snapshots) {
    const auto img = [&](const std::string& b64, const std::string& alt, const std::string& cap) {
      return std::string(alt.find("features") != std::string::npos ? "<figure class='wide'>" : "<figure>") +
             "<img alt='" + Escape(alt) + "' src='data:image/jpeg;base64," + b64 + "'><figcaption>" + cap +
             "</figcaption></figure>";
    };
    const std::string n = std::to_string(f.frame);
    s +=
        "<h3>Frame " + n + " (t = " + Num(f.timestamp_s, 2) + " s)</h3><p class='cap'>" +
        std::to_string(f.features) + " features, " + std::to_string(f.tracked) +
        " tracked; with depth: " + std::to_string(f.counts.lidar) + " LiDAR, " +
        std::to_string(f.counts.densified) + " densified, " + std::to_string(f.counts.triangulated) +
        " triangulated. D<sup>s</sup>: " + std::to_string(f.lidar_returns) + " returns; OR_t covers " +
        Num(100 * f.or_fraction, 1) + " % of the panorama.</p><div class='snap'>" +
        img(f.panorama, "frame " + n + " features", "Panorama with its features") +
        img(f.sparse, "frame " + n + " sparse depth",
            "D<sup>s</sup>: LiDAR returns projected into the panorama (enlarged)") +
        img(f.dense, "frame " + n + " dense depth", "D̂: densified depth; darker outside OR_t (not trusted)") +
        img(f.or_region, "frame " + n + " OR_t",
            "OR_t (green): where D̂ is trusted and features get a range") +
        img(f.mask, "frame " + n + " mask",
            "Features' mask (red): the ego vehicle and the image bands where no feature is taken") +
        "</div>";
  }
  return s;
}

std::string Summary(const ReportInput& in) {
  const double length = in.path.empty() ? 0 : in.path.back().distance_m;
  int closed = 0;
  for (const auto& l : in.loops) closed += l.closed;
  std::ostringstream s;
  s << in.frames.size() << " frames, " << Num(length >= 1000 ? length / 1000 : length, 2)
    << (length >= 1000 ? " km" : " m") << " of reference path; ATE RMSE "
    << Num(in.evaluation.ate.stats.rmse, 3) << " m; " << in.keyframe_frames.size() << " keyframes; " << closed
    << " loops closed of " << in.loops.size() << " verified candidates.";
  return s.str();
}

}  // namespace

std::string RenderReportHtml(const ReportInput& in) {
  int plots = 0;
  const auto plot = [&](const std::string& svg_text, const std::string& none) {
    if (svg_text.empty()) return "<p class='cap'>" + none + "</p>";
    ++plots;
    return svg_text;
  };
  std::ostringstream s;
  s << "<!doctype html><html lang='en'><head><meta charset='utf-8'><meta name='viewport' "
       "content='width=device-width'><title>"
    << Escape(in.title) << "</title><style>" << kStyle << "</style><script>" << kScript
    << "</script></head><body><main><section id='sec-head'><h1>" << Escape(in.title) << "</h1><p>"
    << Escape(Summary(in)) << "</p>" << MetricsTable(in);

  s << "</section><section id='sec-top'><h2>Trajectory, top view</h2><p class='toggles'>"
    << Toggle("t-gt", "ground truth", true) << Toggle("t-est", "estimate", true)
    << Toggle("t-kf", "keyframes", true) << Toggle("t-loop", "closed loops", true)
    << Toggle("t-rej", "rejected loop candidates", false) << "</p>"
    << plot(report::TopView(in), "No estimated pose was paired with a reference pose.")
    << "<p class='cap'>The estimate after the " << Escape(in.alignment)
    << " alignment to the reference (Umeyama, as the ATE), coloured by its translation error at each frame, "
       "over the reference path (wide grey). Loops join the query keyframe's place to the candidate's "
       "(hover for BoW score and inliers). Decimated to at most "
    << kMaxPathVertices << " vertices per line.</p>";

  s << "</section><section id='sec-ape'><h2>Error along the path</h2>"
    << plot(report::ErrorAlongPath(in), "No per-frame errors.")
    << "<p class='cap'>Absolute pose error (translation) of each frame after the alignment, against the "
       "distance "
       "travelled along the reference path; a closed loop usually shows as a drop.</p>";

  s << "</section><section id='sec-rel'><h2>Relative error per sub-trajectory length</h2><div "
       "class='row'><div>"
    << plot(report::PerLength(in, false), "No sub-trajectory as long as the shortest length.")
    << "</div><div>" << plot(report::PerLength(in, true), "No sub-trajectory as long as the shortest length.")
    << "</div></div>"
    << "<p class='cap'>KITTI devkit definition: a sub-trajectory starts every step frames and ends where the "
       "reference path first exceeds length L; its translation (RTE) and rotation (RRE) error are divided by "
       "L. "
       "Each box holds every sub-trajectory of that length; the run's RTE / RRE is the mean over all of "
       "them.</p>";

  s << "</section><section id='sec-frame'><h2>Per frame</h2><h3>Tracking and keyframes</h3>"
    << plot(report::TrackingPlot(in), "No frames.") << "<h3>Where the features' depth comes from</h3>"
    << plot(report::DepthSourcePlot(in), "No frames.")
    << "<p class='cap'>A feature has a range when it lies in OR_t, the region where the densified depth D̂ is "
       "trusted. Blue: a LiDAR return of D<sup>s</sup> falls in the feature's own pixel (the range is still "
       "D̂'s, "
       "sampled there). Light blue: no return in that pixel, the range is densified between returns. Orange: "
       "no range from D̂, but tracking matched the feature to a map point made by triangulation. Features "
       "without a range whose map point came from an earlier frame's depth are counted in none of these.</p>"
    << "<h3>Depth association (Algorithm 1)</h3>"
    << plot(report::AssociationPlot(in), "Depth association is off in this run.")
    << "<p class='cap'>Map points moved by the depth of the current frame, per policy; refused: the move "
       "would have been θ or more.</p>"
    << "<h3>Stage times</h3>" << plot(report::StageTimePlot(in), "No stage times.")
    << "<p class='cap'>Wall time of each stage per frame; spikes are keyframes (mapping: point creation, "
       "local BA, culling) and loop closures.</p>";

  s << "</section><section id='sec-map'><h2>Map, top view by provenance</h2><p class='toggles'>"
    << Toggle("t-m0", "from depth", true) << Toggle("t-m1", "triangulated", true)
    << Toggle("t-m2", "moved by depth association", true) << Toggle("t-mpath", "trajectory", true) << "</p>"
    << plot(report::MapView(in), "The map is empty.")
    << "<p class='cap'>Map points at the end of the run, in the reference frame (the ATE alignment applied), "
       "coloured as in map.ply; at most "
    << kMaxMapPoints << " drawn.</p>";

  s << "</section><section id='sec-loops'><h2>Loop closing</h2>" << LoopTable(in);
  s << "</section><section id='sec-frames'><h2>Frames</h2>" << Snapshots(in);

  s << "</section><section id='sec-more'><h2>Mean stage time per frame (ms)</h2><table><tr>";
  for (const auto& [k, v] : in.stage_ms) s << "<th>" << Escape(k) << "</th>";
  s << "</tr><tr>";
  for (const auto& [k, v] : in.stage_ms) s << "<td>" << Num(v, 2) << "</td>";
  s << "</tr></table>";
  if (!in.ego_mask_jpeg_base64.empty()) {
    s << "<h2>Ego-vehicle mask</h2><p class='cap'>" << Escape(in.ego_mask_caption)
      << "</p><img style='max-width:100%' alt='ego-vehicle mask' src='data:image/jpeg;base64,"
      << in.ego_mask_jpeg_base64 << "'>";
  }
  s << "<h2>Effective configuration</h2><pre>" << Escape(in.config_yaml) << "</pre>"
    << "</section><p id='report-status' data-status='pending' data-expected='" << plots
    << "'>Page check did not run (scripts off?).</p></main></body></html>\n";
  return s.str();
}

}  // namespace hdpv::pipeline
