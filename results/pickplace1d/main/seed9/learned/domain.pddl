(define (domain pickplace1d)
  (:requirements :strips :typing)
  (:types block target robot)
  (:predicates
    (Covers ?x0 - block ?x1 - target)
    (Holding ?x0 - robot ?x1 - block)
    (HandEmpty ?x0 - robot)
  )

  ; controller: PickPlace()
  (:action PickPlace0
    :parameters (?block0 - block ?robot0 - robot ?target0 - target)
    :precondition (and (Holding ?robot0 ?block0))
    :effect (and
        (Covers ?block0 ?target0)
        (HandEmpty ?robot0)
        (not (Holding ?robot0 ?block0)))
  )

  ; controller: PickPlace()
  (:action PickPlace1
    :parameters (?block0 - block ?robot0 - robot)
    :precondition (and (HandEmpty ?robot0))
    :effect (and
        (Holding ?robot0 ?block0)
        (not (HandEmpty ?robot0)))
  )

  ; controller: PickPlace()
  (:action PickPlace2
    :parameters (?block0 - block ?robot0 - robot ?target0 - target)
    :precondition (and
        (Covers ?block0 ?target0)
        (HandEmpty ?robot0))
    :effect (and
        (Holding ?robot0 ?block0)
        (not (Covers ?block0 ?target0))
        (not (HandEmpty ?robot0)))
  )

  ; controller: PickPlace()
  (:action PickPlace3
    :parameters (?block0 - block ?robot0 - robot)
    :precondition (and (Holding ?robot0 ?block0))
    :effect (and
        (HandEmpty ?robot0)
        (not (Holding ?robot0 ?block0)))
  )
)
