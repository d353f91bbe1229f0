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
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block2)
        (GripperOpen ?robot0)
        (On ?block0 ?block1)
        (On ?block0 ?block2))
    :effect (and
        (Holding ?robot0 ?block0)
        (On ?block2 ?block1)
        (not (Clear ?block0))
        (not (GripperOpen ?robot0))
        (not (On ?block0 ?block1))
        (not (On ?block0 ?block2)))
  )

  ; controller: Pick(?robot0, ?block0)
  (:action Pick1
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block2)
        (On ?block0 ?block1)
        (On ?block0 ?block2))
    :effect (and
        (Holding ?robot0 ?block0)
        (not (Clear ?block0))
        (not (On ?block0 ?block1))
        (not (On ?block0 ?block2)))
  )

  ; controller: Pick(?robot0, ?block0)
  (:action Pick2
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block2)
        (GripperOpen ?robot0)
        (On ?block0 ?block1)
        (On ?block0 ?block2)
        (OnTable ?block0))
    :effect (and
        (Holding ?robot0 ?block0)
        (On ?block2 ?block1)
        (OnTable ?block2)
        (not (Clear ?block0))
        (not (On ?block0 ?block1))
        (not (On ?block0 ?block2))
        (not (OnTable ?block0)))
  )

  ; controller: Pick(?robot0, ?block0)
  (:action Pick3
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block2)
        (On ?block0 ?block1)
        (On ?block0 ?block2))
    :effect (and
        (Holding ?robot0 ?block0)
        (On ?block2 ?block1)
        (not (Clear ?block0))
        (not (On ?block0 ?block1))
        (not (On ?block0 ?block2)))
  )

  ; controller: Pick(?robot0, ?block0)
  (:action Pick4
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block ?block3 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block2)
        (Clear ?block3)
        (On ?block0 ?block1)
        (On ?block0 ?block2)
        (On ?block0 ?block3))
    :effect (and
        (Holding ?robot0 ?block0)
        (On ?block1 ?block2)
        (On ?block1 ?block3)
        (not (Clear ?block0))
        (not (On ?block0 ?block1))
        (not (On ?block0 ?block2))
        (not (On ?block0 ?block3)))
  )

  ; controller: Pick(?robot0, ?block0)
  (:action Pick5
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block ?block3 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block2)
        (Clear ?block3)
        (GripperOpen ?robot0)
        (On ?block0 ?block1)
        (On ?block0 ?block2)
        (On ?block3 ?block1)
        (On ?block3 ?block2)
        (OnTable ?block3))
    :effect (and
        (Holding ?robot0 ?block0)
        (On ?block2 ?block1)
        (not (Clear ?block0))
        (not (On ?block0 ?block1))
        (not (On ?block0 ?block2))
        (not (On ?block3 ?block2)))
  )

  ; controller: Pick(?robot0, ?block0)
  (:action Pick6
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block2)
        (GripperOpen ?robot0)
        (On ?block0 ?block1)
        (On ?block0 ?block2))
    :effect (and
        (Holding ?robot0 ?block0)
        (On ?block2 ?block1)
        (OnTable ?block2)
        (not (Clear ?block0))
        (not (On ?block0 ?block1))
        (not (On ?block0 ?block2)))
  )

  ; controller: Pick(?robot0, ?block0)
  (:action Pick7
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block2)
        (On ?block0 ?block2))
    :effect (and
        (Holding ?robot0 ?block0)
        (On ?block2 ?block1)
        (not (Clear ?block0))
        (not (On ?block0 ?block2)))
  )

  ; controller: Pick(?robot0, ?block0)
  (:action Pick8
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block ?block3 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block2)
        (Clear ?block3)
        (On ?block0 ?block1)
        (On ?block0 ?block2)
        (On ?block0 ?block3)
        (On ?block1 ?block2)
        (On ?block3 ?block1)
        (On ?block3 ?block2)
        (OnTable ?block2))
    :effect (and
        (Holding ?robot0 ?block0)
        (On ?block1 ?block3)
        (not (Clear ?block0))
        (not (On ?block0 ?block1))
        (not (On ?block0 ?block2))
        (not (On ?block0 ?block3))
        (not (On ?block3 ?block1)))
  )

  ; controller: Pick(?robot0, ?block0)
  (:action Pick9
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block ?block3 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block2)
        (Clear ?block3)
        (GripperOpen ?robot0)
        (On ?block0 ?block1)
        (On ?block0 ?block2)
        (On ?block0 ?block3)
        (OnTable ?block0))
    :effect (and
        (Holding ?robot0 ?block0)
        (On ?block2 ?block1)
        (On ?block2 ?block3)
        (OnTable ?block2)
        (not (Clear ?block0))
        (not (On ?block0 ?block1))
        (not (On ?block0 ?block2))
        (not (On ?block0 ?block3))
        (not (OnTable ?block0)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack0
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block ?block3 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block2)
        (Holding ?robot0 ?block3)
        (On ?block0 ?block1)
        (On ?block0 ?block2))
    :effect (and
        (Clear ?block3)
        (On ?block3 ?block0)
        (On ?block3 ?block1)
        (On ?block3 ?block2)
        (not (Holding ?robot0 ?block3))
        (not (On ?block0 ?block1))
        (not (On ?block0 ?block2)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack1
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block2)
        (Holding ?robot0 ?block1)
        (On ?block0 ?block2))
    :effect (and
        (Clear ?block1)
        (On ?block1 ?block0)
        (On ?block1 ?block2)
        (not (Holding ?robot0 ?block1))
        (not (On ?block0 ?block2)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack2
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block2)
        (GripperOpen ?robot0)
        (Holding ?robot0 ?block1)
        (On ?block0 ?block2)
        (OnTable ?block0))
    :effect (and
        (Clear ?block1)
        (On ?block1 ?block0)
        (On ?block1 ?block2)
        (not (Holding ?robot0 ?block1))
        (not (On ?block0 ?block2))
        (not (OnTable ?block0)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack3
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block ?block3 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block2)
        (Clear ?block3)
        (GripperOpen ?robot0)
        (Holding ?robot0 ?block1)
        (On ?block0 ?block2)
        (On ?block0 ?block3)
        (On ?block3 ?block2)
        (OnTable ?block3))
    :effect (and
        (Clear ?block1)
        (On ?block1 ?block0)
        (On ?block1 ?block2)
        (On ?block1 ?block3)
        (not (Holding ?robot0 ?block1))
        (not (On ?block0 ?block2)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack4
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (GripperOpen ?robot0)
        (Holding ?robot0 ?block2)
        (On ?block0 ?block1)
        (OnTable ?block0))
    :effect (and
        (Clear ?block2)
        (On ?block2 ?block0)
        (On ?block2 ?block1)
        (OnTable ?block2)
        (not (Holding ?robot0 ?block2))
        (not (On ?block0 ?block1))
        (not (OnTable ?block0)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack5
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (GripperOpen ?robot0)
        (Holding ?robot0 ?block2)
        (On ?block0 ?block1))
    :effect (and
        (Clear ?block2)
        (On ?block2 ?block0)
        (On ?block2 ?block1)
        (not (Holding ?robot0 ?block2)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack6
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block ?block3 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block2)
        (Holding ?robot0 ?block3)
        (On ?block0 ?block2)
        (On ?block1 ?block0)
        (On ?block1 ?block2))
    :effect (and
        (Clear ?block3)
        (On ?block1 ?block3)
        (On ?block3 ?block0)
        (On ?block3 ?block2)
        (not (Holding ?robot0 ?block3))
        (not (On ?block0 ?block2)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack7
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block2)
        (GripperOpen ?robot0)
        (Holding ?robot0 ?block1)
        (On ?block0 ?block2)
        (On ?block2 ?block0))
    :effect (and
        (Clear ?block1)
        (On ?block1 ?block0)
        (On ?block2 ?block1)
        (not (Holding ?robot0 ?block1))
        (not (On ?block0 ?block2)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack8
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Holding ?robot0 ?block2)
        (On ?block0 ?block1))
    :effect (and
        (Clear ?block2)
        (GripperOpen ?robot0)
        (On ?block2 ?block0)
        (On ?block2 ?block1)
        (not (Holding ?robot0 ?block2))
        (not (On ?block0 ?block1)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack9
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (GripperOpen ?robot0)
        (Holding ?robot0 ?block2)
        (On ?block0 ?block1)
        (OnTable ?block1))
    :effect (and
        (Clear ?block2)
        (Holding ?robot0 ?block1)
        (On ?block2 ?block0)
        (On ?block2 ?block1)
        (not (Holding ?robot0 ?block2)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack10
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block ?block3 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block3)
        (GripperOpen ?robot0)
        (Holding ?robot0 ?block2)
        (On ?block0 ?block1)
        (On ?block0 ?block3)
        (On ?block2 ?block3))
    :effect (and
        (Clear ?block2)
        (On ?block2 ?block0)
        (On ?block2 ?block1)
        (not (Holding ?robot0 ?block2))
        (not (On ?block0 ?block1))
        (not (On ?block0 ?block3)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack11
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block ?block3 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block3)
        (Holding ?robot0 ?block2)
        (On ?block0 ?block1)
        (On ?block0 ?block3)
        (On ?block3 ?block1)
        (OnTable ?block1))
    :effect (and
        (Clear ?block2)
        (On ?block2 ?block0)
        (On ?block2 ?block1)
        (On ?block2 ?block3)
        (On ?block3 ?block0)
        (not (Holding ?robot0 ?block2))
        (not (On ?block0 ?block3)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack12
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block ?block3 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block2)
        (Clear ?block3)
        (GripperOpen ?robot0)
        (Holding ?robot0 ?block1)
        (On ?block0 ?block2)
        (On ?block0 ?block3)
        (OnTable ?block0))
    :effect (and
        (Clear ?block1)
        (On ?block1 ?block0)
        (On ?block1 ?block2)
        (On ?block1 ?block3)
        (OnTable ?block1)
        (not (Holding ?robot0 ?block1))
        (not (On ?block0 ?block2))
        (not (On ?block0 ?block3))
        (not (OnTable ?block0)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack13
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Holding ?robot0 ?block2)
        (On ?block0 ?block1))
    :effect (and
        (Clear ?block2)
        (On ?block2 ?block0)
        (not (Holding ?robot0 ?block2))
        (not (On ?block0 ?block1)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack14
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block ?block3 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block1)
        (Clear ?block2)
        (Holding ?robot0 ?block3)
        (On ?block0 ?block1)
        (On ?block2 ?block1)
        (OnTable ?block2))
    :effect (and
        (Clear ?block3)
        (On ?block2 ?block0)
        (On ?block2 ?block3)
        (On ?block3 ?block0)
        (On ?block3 ?block1)
        (not (Holding ?robot0 ?block3))
        (not (On ?block0 ?block1)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack15
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block2)
        (GripperOpen ?robot0)
        (Holding ?robot0 ?block1)
        (On ?block0 ?block2)
        (OnTable ?block0)
        (OnTable ?block2))
    :effect (and
        (Clear ?block1)
        (On ?block1 ?block0)
        (On ?block1 ?block2)
        (On ?block2 ?block0)
        (OnTable ?block1)
        (not (Holding ?robot0 ?block1))
        (not (On ?block0 ?block2))
        (not (OnTable ?block0)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack16
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block ?block3 - block)
    :precondition (and
        (Clear ?block0)
        (Clear ?block2)
        (Clear ?block3)
        (GripperOpen ?robot0)
        (Holding ?robot0 ?block1)
        (On ?block0 ?block2)
        (On ?block0 ?block3)
        (On ?block3 ?block0)
        (On ?block3 ?block2)
        (OnTable ?block3))
    :effect (and
        (Clear ?block1)
        (On ?block1 ?block0)
        (On ?block1 ?block2)
        (On ?block1 ?block3)
        (On ?block3 ?block1)
        (not (Holding ?robot0 ?block1))
        (not (On ?block0 ?block2))
        (not (On ?block0 ?block3)))
  )
)
