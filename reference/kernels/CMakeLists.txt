# The per-sample maths the shaders mirror line by line (header-only): the Real type, the own
# exp2/log2/pow, sampling, classification, shading and compositing.
