// mapprior info MODEL: the model card and config stored in a weights file's metadata.
#include <iomanip>
#include <iostream>
#include <memory>

#include "commands.h"
#include "mapprior/core/error.h"
#ifdef MAPPRIOR_HAVE_MODEL
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/safetensors.h"
#endif

namespace mapprior::cli {

void register_info(CLI::App& app, Registry& reg) {
  struct Args {
    std::string model;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "info", "Print the model card and config of a weights file (.safetensors)");
  cmd->add_option("model", a->model, "Weights file, e.g. assets/models/prior.safetensors")
      ->required();
  cmd->add_flag("--json", a->json, "Print the card as JSON");
  reg.push_back({cmd, [a]() -> int {
#ifdef MAPPRIOR_HAVE_MODEL
                   nlohmann::json card = read_model_card(a->model);
                   SafeTensors st = read_safetensors(a->model);  // validates the whole file
                   long params = 0;
                   for (const auto& [name, t] : st.tensors) params += t.numel();
                   card["tensors"] = st.tensors.size();
                   card["parameters"] = params;
                   if (a->json) {
                     std::cout << card.dump(2) << "\n";
                     return 0;
                   }
                   std::cout << a->model << "\n"
                             << "  kind        " << card["kind"].get<std::string>() << "\n"
                             << "  tensors     " << st.tensors.size() << "\n"
                             << "  parameters  " << params << "\n"
                             << "config\n";
                   for (auto it = card["config"].begin(); it != card["config"].end(); ++it)
                     std::cout << "  " << std::left << std::setw(18) << it.key() + " " << it.value().dump()
                               << "\n";
                   std::cout << "model card\n";
                   if (card["card"].is_object()) {
                     for (auto it = card["card"].begin(); it != card["card"].end(); ++it)
                       std::cout << "  " << std::left << std::setw(18) << it.key() + " "
                                 << (it.value().is_string() ? it.value().get<std::string>()
                                                            : it.value().dump())
                                 << "\n";
                   } else {
                     std::cout << "  " << card["card"].dump() << "\n";
                   }
                   return 0;
#else
                   throw ModelError("this mapprior was built without LibTorch; rebuild with it "
                                    "to read model files");
#endif
                 }});
}

}  // namespace mapprior::cli
