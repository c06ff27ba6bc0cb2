"""voxtrav_train: training, evaluation, export and quantization of voxtrav's traversability network.

Runs on Debian's /usr/bin/python3 with python3-torch; an installable package (pyproject.toml beside
it) that needs voxtrav_weights (weights_format/python), the model-file reader/writer. The
coordinate rules (which voxels a strided or generative convolution produces, which input feeds
which output through which weight) come from the C++ kernels through the pybind11 module
_voxtrav_native, so training computes exactly the graph the runtime executes. Modules:

  constants the numbers shared with the C++ headers (window, label status codes, object types)
  native    finds and imports _voxtrav_native (built into <build>/python)
  sparse    sparse convolution in plain PyTorch on the C++ rulebooks (gather, matmul, scatter)
  model     the network of weights_format/SPEC.md (encoder, generative decoder, pruning, head)
  labels    label files of voxtrav-sim (HDF5) and their window-frame aggregation
  crops     80 x 80 x 40 training crops in the map's window convention, flood fill, augmentation
  metric    the paper's RMSE over TP, FN and FP voxels
  train     the training command (torchrun-capable)
  scoring   the C++ executor's paper-metric RMSE and pruning-threshold sweep (evaluate, export, train)
  evaluate  Table II, renders
  volumetric  hand-made scenes a 2.5D map gets wrong (table, low overhang, mezzanine): scores, renders
  export    batch-norm folding, fp32 export, calibration and int8 quantization
"""
