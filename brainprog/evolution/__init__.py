"""Brain programming: variation, the engine, fitness evaluation."""
