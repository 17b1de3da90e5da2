"""Studies apart from the product, run as ``rgg research <study>``: what selects a feasible plan
among candidates, where attribution maps point, the lambda x budget sweep, the restoration gap's
options, readings and threshold, and the study-only training of gap predictors and of the
discriminator-guidance baseline. The product (``rgg_ros.cli``, the nodes) never imports this package."""
