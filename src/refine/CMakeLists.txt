# The refine pipeline's evaluation and pictures: the model (LibTorch) joined with the metrics and io.
mapprior_module(refine PUBLIC_LIBS mapprior::model mapprior::eval mapprior::io mapprior::core)
