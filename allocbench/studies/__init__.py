"""Studies built on the family-blind harness, each with its own report sections: the paper's
experiments (:mod:`.paper_report`); the scaling study is :mod:`allocbench.scaling`."""
