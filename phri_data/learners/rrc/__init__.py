"""`rrc`: one reward-rational learner of θ from every kind of feedback.

Reward-rational (implicit) choice (Jeon, Milli & Dragan, "Reward-rational (implicit) choice: a
unifying formalism for reward learning", NeurIPS 2020): each feedback is a choice c from a set
C, grounded in trajectories by ψ, and the person chooses Boltzmann-rationally; in this
package's cost form P(c | θ) ∝ exp(−β θᵀΦ(ψ(c))). Modules, low to high:

* `likelihood`: log P(c | θ) per kind over a belief support (pure numpy);
* `grounding`: the choice sets C of corrections, demonstrations and e-stops as features;
* `belief`: the grid belief over θ (qmdp's grid and prior), Bayes update, mean, entropy;
* `query`: comparison selection by information gain, volume removal or at random;
* `learner`: `RRCLearner`, the registered ``rrc``.
"""
