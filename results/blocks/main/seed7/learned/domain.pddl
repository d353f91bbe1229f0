(define (domain blocks)
  (:requirements :strips :typing)
  (:types block robot)
  (:predicates
    (On ?x0 - block ?x1 - block)
    (OnTable ?x0 - block)
    (GripperOpen ?x0 - robot)
    (Holding ?x0 - robot ?x1 - block)
    (Clear ?x0 - block)
  )

  ; controller: Pick(?robot0, ?block0)
  (:action Pick0
    :parameters (?robot0 - robot ?block0 - block ?block1 - block)
    :precondition (and
        (Clear ?block0)
        (GripperOpen ?robot0)
        (On ?block0 ?block1))
    :effect (and
        (Clear ?block1)
        (Holding ?robot0 ?block0)
        (not (Clear ?block0))
        (not (GripperOpen ?robot0))
        (not (On ?block0 ?block1)))
  )

  ; controller: Pick(?robot0, ?block0)
  (:action Pick1
    :parameters (?robot0 - robot ?block0 - block)
    :precondition (and
        (Clear ?block0)
        (GripperOpen ?robot0)
        (OnTable ?block0))
    :effect (and
        (Holding ?robot0 ?block0)
        (not (Clear ?block0))
        (not (GripperOpen ?robot0))
        (not (OnTable ?block0)))
  )

  ; controller: PutOnTable(?robot0)
  (:action PutOnTable0
    :parameters (?robot0 - robot ?block0 - block)
    :precondition (and (Holding ?robot0 ?block0))
    :effect (and
        (Clear ?block0)
        (GripperOpen ?robot0)
        (OnTable ?block0)
        (not (Holding ?robot0 ?block0)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack0
    :parameters (?robot0 - robot ?block0 - block ?block1 - block)
    :precondition (and
        (Clear ?block0)
        (Holding ?robot0 ?block1))
    :effect (and
        (Clear ?block1)
        (GripperOpen ?robot0)
        (On ?block1 ?block0)
        (not (Clear ?block0))
        (not (Holding ?robot0 ?block1)))
  )
)
