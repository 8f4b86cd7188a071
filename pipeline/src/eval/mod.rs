//! Evaluation against ground truth: part IoU, weighted IoU/precision/recall, binomial test.
