"""Campaign 3 (thesis ch. 6): reconsolidation after undrained cyclic shear; docs/campaign3.md."""
