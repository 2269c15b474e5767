"""Tools on the library: the benchmark (``pa-osc bench``), the paper's cases (``pa-osc paper``)."""
