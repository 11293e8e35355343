"""Search algorithms with their params, all behind one ask/tell interface.

base       the Strategy interface (ask, tell, checkpoint, restore)
ga         the paper's genetic algorithm: select, breed, mutate (PaperGA)
paper      the paper's GA behind the strategy interface
cmaes      CMA-ES (the `cma` package) on the flattened genome
openai_es  OpenAI-ES: antithetic perturbations, rank shaping, Adam
qd         MAP-Elites and CMA-ME (pyribs): an archive over gait descriptors
ribsstate  pyribs objects' state as plain JSON data, and back
options    every strategy's params (GA, CMAES, OpenAIES, QD), as frozen
           dataclasses an experiment file's tables build
budget     populations and generations within a budget in evaluations
registry   the strategies by name (`experiment.strategy`)
stepper    one run's generation step, whatever its strategy (Stepper)
"""
