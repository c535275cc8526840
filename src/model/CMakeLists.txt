# LibTorch only (plus core): this module must build on a GPU machine without GDAL or OpenCV.
mapprior_module(model PUBLIC_LIBS mapprior::core ${TORCH_LIBRARIES})
target_precompile_headers(mapprior_model PRIVATE <torch/torch.h>)
