"""The semantic backward planner (thesis ch. 4-6): grounding, relevance, regression, trees."""
