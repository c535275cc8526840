// mapprior dataset build | preview
#include <iostream>

#include "commands.h"
#include "mapprior/core/error.h"
#include "mapprior/data/dataset_builder.h"

namespace mapprior::cli {

void register_dataset(CLI::App& app, Registry& reg) {
  auto* ds = app.add_subcommand("dataset", "Build and inspect training-window datasets");
  ds->require_subcommand(1);

  auto opt = std::make_shared<DatasetBuildOptions>();
  auto sources = std::make_shared<std::vector<std::string>>();
  auto* build = ds->add_subcommand(
      "build",
      "Cut rotated 192 x 192 train/val windows from real maps (default: the SUMO nets of DESIGN "
      "§2: Berlin DRT, Bologna acosta and pasubio rebuilt with sidewalks) into DIR/train.mpw, "
      "DIR/val.mpw and DIR/manifest.json. Validation windows come from fixed hold-out blocks "
      "that no train window touches.");
  build->add_option("--out,-o", opt->out, "Output directory")->required();
  build->add_option("--train", opt->train_windows, "Number of train windows");
  build->add_option("--val", opt->val_windows, "Number of validation windows");
  build->add_option("--seed", opt->seed, "Random seed (same seed, same files)");
  build->add_option("--road-centred", opt->road_centred,
                    "Probability a window is centred on a road pixel");
  build->add_option("--min-drivable", opt->min_drivable,
                    "Reject windows with less drivable area than this fraction");
  build->add_option("--holdout-x0", opt->holdout_x0,
                    "Hold-out block start, as a fraction of each source's width");
  build->add_option("--holdout-x1", opt->holdout_x1, "Hold-out block end (fraction)");
  build->add_option("--source", *sources,
                    "A map source NAME=PATH[:rebuild] (repeatable; replaces the defaults). "
                    "':rebuild' runs netconvert --sidewalks.guess --crossings.guess first");
  reg.push_back({build, [opt, sources]() {
                   if (!sources->empty()) {
                     opt->sources.clear();
                     for (std::string s : *sources) {
                       DatasetSource src;
                       auto eq = s.find('=');
                       if (eq == std::string::npos)
                         throw InputError("--source '" + s + "': expected NAME=PATH[:rebuild]");
                       src.name = s.substr(0, eq);
                       std::string path = s.substr(eq + 1);
                       const std::string suffix = ":rebuild";
                       if (path.size() > suffix.size() &&
                           path.compare(path.size() - suffix.size(), suffix.size(), suffix) == 0) {
                         src.rebuild_sidewalks = true;
                         path.resize(path.size() - suffix.size());
                       }
                       src.path = path;
                       opt->sources.push_back(src);
                     }
                   }
                   DatasetManifest m = build_dataset(*opt);
                   std::cout << m.json["splits"].dump(2) << std::endl;
                   return 0;
                 }});

  auto popt = std::make_shared<PreviewOptions>();
  auto* preview = ds->add_subcommand("preview", "Write a contact-sheet PNG of dataset windows");
  preview->add_option("--data,-d", popt->data, "Dataset directory (from dataset build)")->required();
  preview->add_option("--split", popt->split, "train or val");
  preview->add_option("--count", popt->count, "Windows on the sheet");
  preview->add_option("--columns", popt->columns, "Windows per row");
  preview->add_option("--seed", popt->seed, "Which windows to show");
  preview->add_option("--out,-o", popt->out, "Output PNG")->required();
  reg.push_back({preview, [popt]() {
                   write_dataset_preview(*popt);
                   return 0;
                 }});
}

}  // namespace mapprior::cli
