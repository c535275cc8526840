# The refine pipeline's evaluation: the model (LibTorch) joined with the metrics.
mapprior_module(refine PUBLIC_LIBS mapprior::model mapprior::eval mapprior::core PRIVATE_LIBS mapprior::io)
