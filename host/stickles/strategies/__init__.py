"""Search strategies on the same evaluator: the paper's GA, CMA-ES (the `cma`
package) and OpenAI-ES, behind one ask/tell interface (see base.py), chosen by
an experiment's `strategy` key (registry.py); budgets in stickle evaluations
(budget.py); figures against them are stickles.figures.evaluations."""
