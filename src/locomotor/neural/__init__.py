"""neural: spiking and non-spiking neuron models, synapses, oscillators, read-outs.

The compiled models are layered: a model's module (e.g. :mod:`~locomotor.neural.izhikevich`,
:mod:`~locomotor.neural.synapses`) holds its parameters, state, checks and steps; the shared
compiled helpers below them (:mod:`~locomotor.neural.synapse_kernels`) and the raw-pointer
memory views at the bottom (:mod:`~locomotor.neural.kernel_memory`) know no model API.
"""
