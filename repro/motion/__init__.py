"""Motion generation (problem 1 of the paper, Eq. 1) assembling the components.

Data flow: scenario file (:mod:`~repro.motion.scenario`) -> problem
(:mod:`~repro.motion.problem`) -> NLP (:mod:`~repro.motion.nlp`, CasADi/IPOPT)
-> trajectory file (:mod:`~repro.trajectory`) -> verification
(:mod:`~repro.verification.verify`) -> report (:mod:`~repro.verification.dynamic`).

:func:`repro.motion.pipeline.run_scenario` does the whole chain.
"""
